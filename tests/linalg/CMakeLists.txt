# Tests of linalg/: the float-rounded supernodal preconditioner and the lent factor values; and
# core/common's SerialCholmod, whose OpenMP handling needs an OpenMP-compiled caller.
otquad_test(test_linalg float_supernodal_factor_test.cpp)
target_link_libraries(test_linalg PRIVATE otquad_linalg otquad_cholmod)

find_package(OpenMP REQUIRED COMPONENTS CXX)
otquad_test(test_serial_cholmod serial_cholmod_test.cpp)
target_link_libraries(test_serial_cholmod PRIVATE otquad_common OpenMP::OpenMP_CXX)
