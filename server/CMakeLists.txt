# otquad-server: the HTTP job service. Only server/http/ includes cpp-httplib.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)

# proto/openapi.yaml compiled in, served at GET /v1/openapi.yaml.
set(_openapi "${PROJECT_SOURCE_DIR}/proto/openapi.yaml")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_openapi}")
file(READ "${_openapi}" _openapi_text)
set(_openapi_cpp "${CMAKE_CURRENT_BINARY_DIR}/openapi_yaml.cpp")
file(GENERATE OUTPUT "${_openapi_cpp}" CONTENT
  "// Generated from proto/openapi.yaml by server/CMakeLists.txt.\n#include \"server/api.h\"\nnamespace otquad::server {\nextern const char* const kOpenApiYaml = R\"otquad_openapi(${_openapi_text})otquad_openapi\";\n}\n")

# The HTTP adapter: the one target that sees httplib.
add_library(otquad_server_http STATIC http/http_types.cpp http/http_server.cpp)
target_include_directories(otquad_server_http PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otquad_server_http PRIVATE PkgConfig::HTTPLIB otquad_flags)

# Everything of the service except the core binding, so tests can run it with fakes.
add_library(otquad_server_lib STATIC
  api.cpp app.cpp artifacts.cpp auth.cpp config.cpp event_log.cpp ids.cpp job.cpp metrics.cpp
  problem.cpp sqlite_job_store.cpp worker_pool.cpp ${_openapi_cpp})
target_include_directories(otquad_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otquad_server_lib
  PUBLIC otquad_server_http nlohmann_json::nlohmann_json spdlog::spdlog Threads::Threads
  PRIVATE SQLite::SQLite3 otquad_flags)
# Only core's header-only pieces (errors, progress) are used here.
target_include_directories(otquad_server_lib PUBLIC $<TARGET_PROPERTY:otquad_core,INTERFACE_INCLUDE_DIRECTORIES>)

# The JobRunner/InputChecker backed by core and codec.
add_library(otquad_server_pipeline STATIC pipeline_binding.cpp)
target_link_libraries(otquad_server_pipeline PUBLIC otquad_server_lib otquad_core otquad_codec PRIVATE otquad_flags)

add_executable(otquad-server main.cpp)
target_link_libraries(otquad-server PRIVATE otquad_app otquad_server_pipeline otquad_flags)
