# Performance features from trial logs (never needs the simulator); plots with cairo; batches with threads.
# fontconfig is cairo's font backend; it is linked directly only to free its caches at exit (release_plot_caches).
pkg_check_modules(FONTCONFIG QUIET IMPORTED_TARGET fontconfig)
eti_require_found(FONTCONFIG_FOUND "fontconfig" libfontconfig-dev)
eti_module(NAME features DEPS eti_common eti_schema GSL::gsl PkgConfig::CAIRO PkgConfig::FONTCONFIG Threads::Threads)
