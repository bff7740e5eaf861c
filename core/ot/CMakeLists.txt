otquad_stage(otquad_ot
  power_diagram.cpp
  coincident_points.cpp
  semi_discrete_ot.cpp
  ot_problem_io.cpp
  ot_multilevel.cpp
  newton_system.cpp
)
target_link_libraries(otquad_ot PUBLIC otquad_common PRIVATE otquad_linalg CGAL::CGAL otquad_cholmod TBB::tbb)
