# The unified PBD/XPBD particle engine; depends only on common + Eigen (+ OpenMP for parallel loops).
eti_module(NAME sim DEPS eti_common Eigen3::Eigen OpenMP::OpenMP_CXX)
