# Finds every third-party dependency once, with a one-line hint naming the Debian package when one is missing.
function(eti_require_found found_var what debian_package)
  if(NOT ${found_var})
    message(FATAL_ERROR "eti: ${what} not found. Install the Debian package '${debian_package}' "
                        "(scripts/setup.sh installs everything).")
  endif()
endfunction()

find_package(Eigen3 3.4 QUIET NO_MODULE)
eti_require_found(Eigen3_FOUND "Eigen 3.4" libeigen3-dev)

find_package(HDF5 QUIET COMPONENTS C)
eti_require_found(HDF5_FOUND "HDF5 (C library)" libhdf5-dev)
add_library(eti_hdf5 INTERFACE)
target_include_directories(eti_hdf5 SYSTEM INTERFACE ${HDF5_INCLUDE_DIRS})
target_link_libraries(eti_hdf5 INTERFACE ${HDF5_C_LIBRARIES})
target_compile_definitions(eti_hdf5 INTERFACE ${HDF5_DEFINITIONS})

find_package(GSL QUIET)
eti_require_found(GSL_FOUND "GSL 2.7" libgsl-dev)

find_package(NLopt QUIET CONFIG)
eti_require_found(NLopt_FOUND "NLopt" libnlopt-dev)

find_package(Bullet QUIET CONFIG)
eti_require_found(BULLET_FOUND "Bullet physics" libbullet-dev)
add_library(eti_bullet INTERFACE)
target_include_directories(eti_bullet SYSTEM INTERFACE ${BULLET_ROOT_DIR}/${BULLET_INCLUDE_DIR})
target_link_libraries(eti_bullet INTERFACE BulletDynamics BulletCollision LinearMath)

find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs videoio)
eti_require_found(OpenCV_FOUND "OpenCV 4" libopencv-dev)

find_package(PkgConfig QUIET)
eti_require_found(PKG_CONFIG_FOUND "pkg-config" pkg-config)
pkg_check_modules(OSMESA QUIET IMPORTED_TARGET osmesa)
eti_require_found(OSMESA_FOUND "OSMesa" libosmesa6-dev)
pkg_check_modules(CAIRO QUIET IMPORTED_TARGET cairo)
eti_require_found(CAIRO_FOUND "cairo" libcairo2-dev)

find_package(CLI11 QUIET CONFIG)
eti_require_found(CLI11_FOUND "CLI11" libcli11-dev)
find_package(nlohmann_json 3 QUIET CONFIG)
eti_require_found(nlohmann_json_FOUND "nlohmann-json" nlohmann-json3-dev)
find_package(fmt QUIET CONFIG)
eti_require_found(fmt_FOUND "fmt" libfmt-dev)

find_package(assimp 5 QUIET CONFIG)
eti_require_found(assimp_FOUND "Assimp (mesh files)" libassimp-dev)

find_package(OpenMP QUIET COMPONENTS CXX)
eti_require_found(OpenMP_CXX_FOUND "OpenMP (part of g++)" build-essential)
find_package(Threads REQUIRED)

if(ETI_BUILD_TESTS)
  find_package(GTest QUIET CONFIG)
  eti_require_found(GTest_FOUND "GoogleTest/GoogleMock" "libgtest-dev libgmock-dev")
  find_package(benchmark QUIET CONFIG)
  eti_require_found(benchmark_FOUND "Google Benchmark" libbenchmark-dev)
endif()
