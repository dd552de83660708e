# Writes trial logs (data-schema/trial-log) while a trial runs.
eti_module(NAME recorder DEPS eti_sim eti_schema)
