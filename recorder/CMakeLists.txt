# Writes trial logs (data-schema/trial-log) while a trial runs.
eti_module(NAME recorder DEPS eti_interaction eti_airway eti_sim eti_schema)
