# Black-box runs of the otquad command line (exit codes, messages, files); uses the report schema
# check of tests/server.
otquad_test(cli_test cli_test.cpp)
target_link_libraries(cli_test PRIVATE otquad_schema_check nlohmann_json::nlohmann_json)
target_compile_definitions(cli_test PRIVATE OTQUAD_CLI_BIN="$<TARGET_FILE:otquad>")
add_dependencies(cli_test otquad)
