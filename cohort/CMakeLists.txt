# The program director's cohort workflow: batch features + scores, caching, shards, agreement statistics, report.
eti_module(NAME cohort DEPS eti_features eti_scoring eti_schema eti_common)
