#pragma once
// What an O-grid pulled back through a disk parameterisation must satisfy, shared by the quad and
// pipeline tests.
#include <vector>

#include <Eigen/Core>

#include "core/mesh/tri_mesh.h"
#include "core/quad/ogrid.h"
#include "core/quad/quad_mesh.h"

namespace otquad::testing {

// Structure (valences: four 3s, the other interior nodes 4, every boundary node in two quads),
// interior nodes interpolated in their triangles, boundary nodes on the boundary polyline, params
// = radius x template nodes, quads oriented like the surface. Returns the quality.
QuadQuality check_ogrid_pullback(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv,
                                 const std::vector<int>& boundary, const OGridTemplate& g, const QuadMesh& q,
                                 double radius = 1.0);

}  // namespace otquad::testing
