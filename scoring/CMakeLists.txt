# Ordinal scoring model: fit (GEE, tree, forward selection, LOSO CV) and apply.
eti_module(NAME scoring DEPS eti_common Eigen3::Eigen GSL::gsl NLopt::nlopt)
target_link_libraries(eti_scoring PUBLIC PkgConfig::CAIRO)
