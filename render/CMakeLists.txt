# SVG pictures of a run (parameter domain with density and quad grid, OT convergence).
add_library(otquad_render STATIC svg.cpp)
target_include_directories(otquad_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(otquad_render PUBLIC otquad_quad otquad_ot PRIVATE otquad_flags)
