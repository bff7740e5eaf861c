otquad_stage(otquad_conformal
  rectangle_map.cpp
  distortion.cpp
  corners.cpp
  disk_sides.cpp
  refine.cpp
  laplacian_system.cpp
  cetm_newton.cpp
  layout.cpp
  harmonic_fallback.cpp
  disk_map.cpp
)
target_link_libraries(otquad_conformal PUBLIC otquad_mesh PRIVATE otquad_linalg otquad_cholmod TBB::tbb)
