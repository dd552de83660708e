# cmake -DOUTPUT=out.cpp -DINPUTS="a.json|b.json" -P EmbedText.cmake
# Writes out.cpp defining eti::schema::embedded_text(name) for each input's file name.
set(body "#include <string_view>\n#include <stdexcept>\n#include <string>\nnamespace eti::schema {\nstd::string_view embedded_text(std::string_view name) {\n")
string(REPLACE "|" ";" INPUTS "${INPUTS}")
foreach(input ${INPUTS})
  get_filename_component(name ${input} NAME)
  file(READ ${input} content HEX)
  string(REGEX REPLACE "([0-9a-f][0-9a-f])" "'\\\\x\\1'," bytes "${content}")
  string(MAKE_C_IDENTIFIER "${name}" ident)
  string(APPEND body "  static constexpr char ${ident}[] = {${bytes} 0};\n")
  string(APPEND body "  if (name == \"${name}\") return std::string_view(${ident}, sizeof(${ident}) - 1);\n")
endforeach()
string(APPEND body "  throw std::out_of_range(\"no embedded schema named \" + std::string(name));\n}\n}  // namespace eti::schema\n")
file(WRITE ${OUTPUT} "${body}")
