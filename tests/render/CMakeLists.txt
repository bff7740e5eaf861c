# Tests of render/: SVG pictures are well-formed and hold the expected elements.
otquad_test(test_render render_test.cpp)
target_link_libraries(test_render PRIVATE otquad_render)
