# Instrument interaction: sensors, calibration, the Bullet rigid layer, haptic force, probes.
eti_module(NAME interaction DEPS eti_airway eti_sim eti_geometry eti_common eti_bullet Eigen3::Eigen Threads::Threads)
