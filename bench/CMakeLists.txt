# Benchmark programs (not run by ctest). Each prints a markdown table.
add_executable(bench_ot bench_ot.cpp)
target_link_libraries(bench_ot PRIVATE otquad_ot otquad_flags)
