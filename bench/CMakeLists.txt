# Benchmark programs (not tests: they time things and print tables).
add_executable(bench_mesh_io bench_mesh_io.cpp)
target_link_libraries(bench_mesh_io PRIVATE otquad_mesh otquad_flags)
target_compile_definitions(bench_mesh_io PRIVATE OTQUAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
