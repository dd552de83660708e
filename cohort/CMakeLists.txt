# The program director's cohort workflow: batch features + scores, caching, shards, agreement statistics, report.
# Cairo draws the report's PNG charts.
eti_module(NAME cohort DEPS eti_features eti_scoring eti_schema eti_common)
target_link_libraries(eti_cohort PUBLIC PkgConfig::CAIRO)
