otquad_test(test_support architecture_test.cpp stats_test.cpp procedural_meshes_test.cpp)
target_link_libraries(test_support PRIVATE otquad_common)
target_compile_definitions(test_support PRIVATE OTQUAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
