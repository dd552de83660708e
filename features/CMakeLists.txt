# Performance features from trial logs (never needs the simulator).
eti_module(NAME features DEPS eti_common eti_schema GSL::gsl)
