# JSON encoding of core's types (density spec in, reports and traces out), shared by the CLI and
# the server. The JSON Schemas of proto/ are embedded so spec checks follow the contract itself.
set(OTQUAD_SCHEMAS density_spec)
set(_embedded "${CMAKE_CURRENT_BINARY_DIR}/embedded_schemas.cpp")
set(_content "// Generated from proto/schemas by codec/CMakeLists.txt.\n#include \"codec/embedded_schemas.h\"\nnamespace otquad::codec {\n")
foreach(s ${OTQUAD_SCHEMAS})
  set(_file "${PROJECT_SOURCE_DIR}/proto/schemas/${s}.schema.json")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_file}")
  file(READ "${_file}" _json)
  string(APPEND _content "extern const char* const k_${s}_schema = R\"otquad_schema(${_json})otquad_schema\";\n")
endforeach()
string(APPEND _content "}  // namespace otquad::codec\n")
file(GENERATE OUTPUT "${_embedded}" CONTENT "${_content}")

add_library(otquad_codec STATIC spec_json.cpp report_json.cpp validation_json.cpp ${_embedded})
target_include_directories(otquad_codec PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otquad_codec PUBLIC otquad_core nlohmann_json::nlohmann_json PRIVATE valijson otquad_flags)
# GCC 12 reports a false -Wrestrict inside valijson's json_pointer.hpp (GCC bug 105651).
set_source_files_properties(spec_json.cpp PROPERTIES COMPILE_OPTIONS -Wno-restrict)
