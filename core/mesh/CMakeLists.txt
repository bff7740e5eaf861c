otquad_stage(otquad_mesh
  mesh_io.cpp
  validate.cpp
  topology.cpp
  parameterization_check.cpp
  boundary_trim.cpp
  boundary_ears.cpp
  narrow_parts.cpp
)
target_link_libraries(otquad_mesh PUBLIC otquad_common PRIVATE OpenMeshCore ZLIB::ZLIB CGAL::CGAL)
