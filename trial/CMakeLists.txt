# The trial layer: a trial's immutable TrialModel, its value TrialState and the one advance() that steps a frame.
eti_module(NAME trial DEPS eti_interaction eti_airway eti_sim eti_schema)
