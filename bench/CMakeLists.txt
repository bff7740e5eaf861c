# Benchmark programs (not tests: they print timings as Markdown tables).
add_executable(bench_quad bench_quad.cpp)
target_link_libraries(bench_quad PRIVATE otquad_quad otquad_render otquad_flags)
