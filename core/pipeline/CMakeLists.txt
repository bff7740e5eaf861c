otquad_stage(otquad_pipeline
  pipeline.cpp
  boundary_conform.cpp
  fidelity.cpp
  brenier_positions.cpp
  quad_equidistribution.cpp
  layout_choice.cpp
  ot_resolution.cpp
  report_warnings.cpp
)
target_link_libraries(otquad_pipeline PUBLIC otquad_conformal otquad_density otquad_ot otquad_quad)
