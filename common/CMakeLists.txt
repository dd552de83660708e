# Core utilities shared by every module: errors, atomic files, HDF5 handles, version information.
find_package(Git QUIET)
set(ETI_GIT_HASH "unknown")
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE ETI_GIT_HASH OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  execute_process(COMMAND ${GIT_EXECUTABLE} status --porcelain --untracked-files=no WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE git_dirty OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT ETI_GIT_HASH)
    set(ETI_GIT_HASH "unknown")
  elseif(git_dirty)
    string(APPEND ETI_GIT_HASH "-dirty")
  endif()
endif()
configure_file(version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/version.cpp @ONLY)
eti_module(NAME common DEPS eti_hdf5 fmt::fmt nlohmann_json::nlohmann_json)
target_sources(eti_common PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/version.cpp)
