# Performance features from trial logs (never needs the simulator); plots with cairo; batches with threads.
eti_module(NAME features DEPS eti_common eti_schema GSL::gsl PkgConfig::CAIRO Threads::Threads)
