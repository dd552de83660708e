# eti_module(NAME <name> [DEPS <targets...>])
# Declares the static library eti_<name> from <folder>/src/*.cpp with the public include folder <folder>/include.
# Sources are globbed so a module can grow file by file without touching shared build files.
function(eti_module)
  cmake_parse_arguments(M "" "NAME" "DEPS" ${ARGN})
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  if(NOT sources)
    set(sources ${PROJECT_SOURCE_DIR}/cmake/empty_module.cpp)
  endif()
  add_library(eti_${M_NAME} STATIC ${sources})
  target_include_directories(eti_${M_NAME} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(eti_${M_NAME} PUBLIC ${M_DEPS} PRIVATE eti_build_flags)
  add_library(eti::${M_NAME} ALIAS eti_${M_NAME})
endfunction()
