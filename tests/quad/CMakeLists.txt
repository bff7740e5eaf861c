# Tests of quad/: grid pull-back, quality measures, CAE exports.
otquad_test(test_quad quad_test_helpers.cpp quad_grid_test.cpp quad_quality_test.cpp quad_export_test.cpp ogrid_test.cpp param_locator_test.cpp)
target_link_libraries(test_quad PRIVATE otquad_quad)

# O-grid pull-back through real disk maps (needs the conformal stage).
otquad_test(test_ogrid_pullback ogrid_pullback_test.cpp ogrid_pullback_checks.cpp)
target_link_libraries(test_ogrid_pullback PRIVATE otquad_quad otquad_conformal)

# The same over every shared disk mesh: minutes of disk maps, so labelled slow.
add_executable(test_ogrid_shared ogrid_shared_test.cpp ogrid_pullback_checks.cpp)
target_link_libraries(test_ogrid_shared PRIVATE otquad_test_support otquad_quad otquad_conformal otquad_flags)
doctest_discover_tests(test_ogrid_shared PROPERTIES TIMEOUT 1800 LABELS slow)

# The quality report's gates and worst quads, and the parameter-domain smoothing pass.
otquad_test(test_quad_smoothing quad_quality_report_test.cpp quad_smoothing_test.cpp)
target_link_libraries(test_quad_smoothing PRIVATE otquad_quad)
