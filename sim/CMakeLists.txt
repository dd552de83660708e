# sim/geometry: shapes, distance queries, BVH, SDF, voxelization, clusters, skinning (no solver state).
# sim/: the unified PBD/XPBD particle engine on top of it (its parallel loops run on eti/common/worker_team.hpp).
file(GLOB_RECURSE geometry_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/geometry/src/*.cpp)
if(NOT geometry_sources)
  set(geometry_sources ${PROJECT_SOURCE_DIR}/cmake/empty_module.cpp)
endif()
add_library(eti_geometry STATIC ${geometry_sources})
target_include_directories(eti_geometry PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/geometry/include)
target_link_libraries(eti_geometry PUBLIC eti_common Eigen3::Eigen PRIVATE eti_build_flags assimp::assimp fmt::fmt)

eti_module(NAME sim DEPS eti_geometry eti_common Eigen3::Eigen)
# The 4-lane bending rows (src/bending_lanes.hpp) are inline helpers on 32-byte GCC vectors, compiled for AVX2 in one
# function chosen at run time; GCC notes that passing such vectors without AVX changes the ABI, which cannot matter
# inside one translation unit (no pragma silences it).
set_source_files_properties(src/gauss_seidel.cpp src/bending_residuals.cpp PROPERTIES COMPILE_OPTIONS -Wno-psabi)

# sim/airway: the neonatal ETI scene (procedural anatomy, bodies, instruments, saliva, difficulty) built into a Model.
add_subdirectory(airway)
# sim/interaction: sensors and calibration, the Bullet rigid layer (proxy laryngoscope, virtual coupling, ray casts),
# haptic force and the per-frame probes.
add_subdirectory(interaction)
