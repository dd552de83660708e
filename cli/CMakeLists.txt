# The `eti` executable. Each subcommand lives in its own cmd_*.cpp and registers itself (see registry.hpp),
# so adding a subcommand never edits a shared file.
if(ETI_SANITIZE)
  # Under the sanitizers the subcommands compile at -O0 (a third less compile time than -O1; they are glue around the
  # libraries, which keep the preset's -O1; the tests keep -O1 too, as some compute references). The last -O wins.
  add_compile_options(-O0)
endif()
file(GLOB command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(eti ${command_sources})
target_link_libraries(eti PRIVATE eti_build_flags eti_recorder eti_replay eti_features eti_scoring eti_cohort eti_bench
                                  eti_interaction eti_airway eti_schema
                                  eti_sim eti_common CLI11::CLI11 fmt::fmt)
set_target_properties(eti PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
