# Benchmark programs (not run by ctest: they time things and print markdown tables).
add_executable(bench_ot bench_ot.cpp)
target_link_libraries(bench_ot PRIVATE otquad_app otquad_ot otquad_flags)
target_compile_definitions(bench_ot PRIVATE OTQUAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_mesh_io bench_mesh_io.cpp)
target_link_libraries(bench_mesh_io PRIVATE otquad_app otquad_mesh otquad_flags)
target_compile_definitions(bench_mesh_io PRIVATE OTQUAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_quad bench_quad.cpp)
target_link_libraries(bench_quad PRIVATE otquad_quad otquad_render otquad_flags)

add_executable(bench_conformal bench_conformal.cpp)
target_link_libraries(bench_conformal PRIVATE otquad_app otquad_conformal otquad_flags)
target_compile_definitions(bench_conformal PRIVATE OTQUAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bench_pipeline bench_pipeline.cpp ${PROJECT_SOURCE_DIR}/tests/support/landmarks.cpp)
target_include_directories(bench_pipeline PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(bench_pipeline PRIVATE otquad_app otquad_pipeline otquad_flags)

add_executable(bench_corners bench_corners.cpp)
target_link_libraries(bench_corners PRIVATE otquad_pipeline otquad_flags)

add_executable(bench_smoothing bench_smoothing.cpp ${PROJECT_SOURCE_DIR}/tests/support/landmarks.cpp)
target_include_directories(bench_smoothing PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(bench_smoothing PRIVATE otquad_pipeline otquad_flags)
