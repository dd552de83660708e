# The machine-readable schemas are the single source of truth. They are embedded into the library at build time
# (so `eti` is self-contained) by generating a C++ source that holds each JSON file's text; so are the features
# contract (its labels name features in explanations), the built-in scenes, the shipped seed model and the seed's
# table 5.5 (bench/realism, read by `eti bench realism`).
set(schema_files ${CMAKE_CURRENT_SOURCE_DIR}/trial-log-v1.json ${CMAKE_CURRENT_SOURCE_DIR}/features-v1.json
                 ${PROJECT_SOURCE_DIR}/scenes/term-default.json
                 ${PROJECT_SOURCE_DIR}/scenes/preterm-difficult.json ${PROJECT_SOURCE_DIR}/scenes/term-coarse.json
                 ${PROJECT_SOURCE_DIR}/models/seed-table-6.2.json
                 ${PROJECT_SOURCE_DIR}/bench/realism/seed-table-5.5.json)
set(generated ${CMAKE_CURRENT_BINARY_DIR}/embedded_schemas.cpp)
string(REPLACE ";" "|" schema_file_list "${schema_files}")
add_custom_command(
  OUTPUT ${generated}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${generated} "-DINPUTS=${schema_file_list}" -P ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  DEPENDS ${schema_files} ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  COMMENT "Embedding data-schema JSON"
  VERBATIM)
eti_module(NAME schema DEPS eti_common)
target_sources(eti_schema PRIVATE ${generated})
# The event and outcome codes as C++ enums, generated from the same schema file (eti/schema/log_enums.hpp).
include(LogEnums)
eti_generate_log_enums(${CMAKE_CURRENT_SOURCE_DIR}/trial-log-v1.json
                       ${CMAKE_CURRENT_BINARY_DIR}/generated/include/eti/schema/log_enums.hpp)
# The probe table (eti/schema/log_probes.hpp): name, width, dtype, units and coupling of each probes/ dataset.
include(LogProbes)
eti_generate_log_probes(${CMAKE_CURRENT_SOURCE_DIR}/trial-log-v1.json
                        ${CMAKE_CURRENT_BINARY_DIR}/generated/include/eti/schema/log_probes.hpp)
target_include_directories(eti_schema PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated/include)
