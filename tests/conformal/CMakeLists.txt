# Tests of conformal/: procedural meshes with known answers, the bundled face, every shared disk.
otquad_test(test_conformal rectangle_map_test.cpp disk_map_test.cpp laplacian_system_test.cpp)
target_link_libraries(test_conformal PRIVATE otquad_conformal)
