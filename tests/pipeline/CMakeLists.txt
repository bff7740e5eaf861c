set(_checks pipeline_checks.cpp ${PROJECT_SOURCE_DIR}/tests/quad/quad_test_helpers.cpp ${PROJECT_SOURCE_DIR}/tests/quad/ogrid_pullback_checks.cpp)

otquad_test(test_pipeline boundary_conform_test.cpp fidelity_test.cpp quad_equidistribution_test.cpp layout_choice_test.cpp ot_resolution_test.cpp pipeline_test.cpp report_warnings_test.cpp ragged_boundary_test.cpp ${_checks})
target_link_libraries(test_pipeline PRIVATE otquad_pipeline)

# The shared scans take minutes (longer under sanitizers): label them so a run can leave them out.
add_executable(test_pipeline_shared pipeline_shared_test.cpp density_fidelity_shared_test.cpp ${_checks})
target_link_libraries(test_pipeline_shared PRIVATE otquad_test_support otquad_pipeline otquad_flags)
doctest_discover_tests(test_pipeline_shared PROPERTIES TIMEOUT 1800 LABELS slow)
