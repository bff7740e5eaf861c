# Tests of mesh/: topology, exact orientation, readers and writers, validation.
otquad_test(test_mesh topology_test.cpp)
target_link_libraries(test_mesh PRIVATE otquad_mesh)
