# Accuracy (error against run time) and stability problems for the particle engine; `eti bench accuracy|stability`.
# cairo draws the error-vs-run-time plots.
eti_module(NAME bench DEPS eti_sim eti_geometry eti_common Eigen3::Eigen PkgConfig::CAIRO)
