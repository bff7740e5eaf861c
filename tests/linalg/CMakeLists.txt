# Tests of linalg/: the float-rounded supernodal preconditioner and the lent factor values.
otquad_test(test_linalg float_supernodal_factor_test.cpp)
target_link_libraries(test_linalg PRIVATE otquad_linalg otquad_cholmod)
