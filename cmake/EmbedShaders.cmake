# Turns the GLSL files in SHADER_DIR into one C++ source (string literals), so the executable
# carries its shaders and can be moved anywhere. Run as: cmake -DSHADER_DIR=.. -DOUTPUT=.. -P
file(GLOB shaders "${SHADER_DIR}/*.vert" "${SHADER_DIR}/*.frag")
list(SORT shaders)
set(body "// Generated from shaders/ by cmake/EmbedShaders.cmake. Do not edit.\n#include <map>\n#include <string>\n\nnamespace flowsculpt::render {\n\nconst std::map<std::string, std::string>& embeddedShaders() {\n    static const std::map<std::string, std::string> shaders = {\n")
foreach(f ${shaders})
  get_filename_component(name "${f}" NAME)
  file(READ "${f}" text)
  string(APPEND body "        {\"${name}\", R\"GLSL(${text})GLSL\"},\n")
endforeach()
string(APPEND body "    };\n    return shaders;\n}\n\n}  // namespace flowsculpt::render\n")
file(WRITE "${OUTPUT}.tmp" "${body}")
file(RENAME "${OUTPUT}.tmp" "${OUTPUT}")
