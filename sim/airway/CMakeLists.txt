# The neonatal ETI scene: procedural, labelled anatomy; bodies in the particle solver; instruments; saliva.
eti_module(NAME airway DEPS eti_sim eti_geometry eti_schema eti_common Eigen3::Eigen)
