otquad_test(test_ot test_ot.cpp coincident_points_test.cpp)
target_link_libraries(test_ot PRIVATE otquad_ot)
otquad_test(test_ot_polygon test_ot_polygon.cpp)
target_link_libraries(test_ot_polygon PRIVATE otquad_ot)
