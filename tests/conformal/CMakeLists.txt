# Tests of conformal/: procedural meshes with known answers, the bundled face, every shared disk.
# Boost.Math (header-only, with CGAL's Boost) is the independent reference for the elliptic map.
find_package(Boost 1.74 REQUIRED)
otquad_test(test_conformal rectangle_map_test.cpp disk_map_test.cpp laplacian_system_test.cpp
            rectangle_to_disk_test.cpp)
target_link_libraries(test_conformal PRIVATE otquad_conformal Boost::headers)
