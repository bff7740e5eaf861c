otquad_stage(otquad_density
  density.cpp
)
target_link_libraries(otquad_density PUBLIC otquad_mesh)
