# Ordinal scoring model: fit (GEE, tree, forward selection, LOSO CV) and apply. Cairo draws the tree picture;
# OpenMP runs independent candidate fits and CV folds in parallel (results are combined in a fixed order).
# The trial-log schema (eti_schema) declares the outcomes a score is shown beside.
eti_module(NAME scoring DEPS eti_schema eti_common Eigen3::Eigen GSL::gsl NLopt::nlopt)
target_link_libraries(eti_scoring PUBLIC PkgConfig::CAIRO OpenMP::OpenMP_CXX)
