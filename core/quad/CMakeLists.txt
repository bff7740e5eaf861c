otquad_stage(otquad_quad
  quad_grid.cpp
  quad_quality.cpp
  quad_export.cpp
  ogrid.cpp
  ogrid_pullback.cpp
  param_locator.cpp
  quad_smoothing.cpp
)
target_link_libraries(otquad_quad PUBLIC otquad_mesh PRIVATE TBB::tbb)
