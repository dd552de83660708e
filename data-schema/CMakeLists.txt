# The machine-readable schemas are the single source of truth. They are embedded into the library at build time
# (so `eti` is self-contained) by generating a C++ source that holds each JSON file's text.
set(schema_files ${CMAKE_CURRENT_SOURCE_DIR}/trial-log-v1.json)
set(generated ${CMAKE_CURRENT_BINARY_DIR}/embedded_schemas.cpp)
add_custom_command(
  OUTPUT ${generated}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${generated} "-DINPUTS=${schema_files}" -P ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  DEPENDS ${schema_files} ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  COMMENT "Embedding data-schema JSON")
eti_module(NAME schema DEPS eti_common)
target_sources(eti_schema PRIVATE ${generated})
