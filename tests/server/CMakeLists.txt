# Tests of server/: unit tests of its parts, the assembled service in-process with a fake
# pipeline, the contract in proto/, and black-box runs of the real otquad-server binary.

add_library(otquad_server_test_support STATIC raw_http.cpp)
target_include_directories(otquad_server_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otquad_server_test_support PRIVATE otquad_flags)

add_library(otquad_schema_check STATIC schema_check.cpp)
target_include_directories(otquad_schema_check PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otquad_schema_check PUBLIC nlohmann_json::nlohmann_json PRIVATE valijson otquad_flags)
target_compile_definitions(otquad_schema_check PRIVATE OTQUAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

otquad_test(server_components_test server_components_test.cpp)
target_link_libraries(server_components_test PRIVATE otquad_server_lib)

otquad_test(server_app_test server_app_test.cpp)
target_link_libraries(server_app_test PRIVATE otquad_server_lib otquad_server_test_support otquad_schema_check PkgConfig::HTTPLIB)

otquad_test(proto_test proto_test.cpp)
target_link_libraries(proto_test PRIVATE otquad_schema_check)

# Black-box tests of the real binary; serial (each starts its own servers).
otquad_test(server_system_test server_system_test.cpp)
target_link_libraries(server_system_test PRIVATE otquad_server_test_support otquad_schema_check PkgConfig::HTTPLIB)
target_compile_definitions(server_system_test PRIVATE OTQUAD_SERVER_BIN="$<TARGET_FILE:otquad-server>")
add_dependencies(server_system_test otquad-server)
# GCC 12 reports a false -Wrestrict inside valijson's json_pointer.hpp (GCC bug 105651).
set_source_files_properties(schema_check.cpp PROPERTIES COMPILE_OPTIONS -Wno-restrict)
