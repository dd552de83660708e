# Deterministic re-run, verification and offscreen rendering of trial logs.
eti_module(NAME replay DEPS eti_sim eti_schema)
