otquad_stage(otquad_conformal
  rectangle_map.cpp
)
target_link_libraries(otquad_conformal PUBLIC otquad_mesh PRIVATE otquad_cholmod)
