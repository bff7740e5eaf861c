otquad_test(test_ot test_ot.cpp)
target_link_libraries(test_ot PRIVATE otquad_ot)
