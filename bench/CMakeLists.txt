# Accuracy (error against run time) and stability problems for the particle engine; `eti bench accuracy|stability`.
# Realism (`eti bench realism`): the comparison of recorded trials' features with the seed's table 5.5
# (realism/seed-table-5.5.json, embedded by data-schema). cairo draws the error-vs-run-time plots.
eti_module(NAME bench DEPS eti_sim eti_geometry eti_schema eti_common Eigen3::Eigen PkgConfig::CAIRO)
