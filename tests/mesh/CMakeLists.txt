# Tests of mesh/: topology, exact orientation, readers and writers, validation.
otquad_test(test_mesh topology_test.cpp mesh_io_test.cpp validate_test.cpp narrow_parts_test.cpp)
# OpenMesh's writers and zlib make the test files of the round trips.
target_link_libraries(test_mesh PRIVATE otquad_mesh OpenMeshCore ZLIB::ZLIB)
