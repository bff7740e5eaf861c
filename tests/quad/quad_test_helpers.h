#pragma once
// Parameterised grid meshes and structural checks shared by the quad tests.
#include <array>
#include <vector>

#include <Eigen/Core>

#include "core/common/box2.h"
#include "core/mesh/tri_mesh.h"
#include "core/quad/quad_mesh.h"

namespace otquad::testing {

// A grid mesh on [0, width] x [0, height] (optionally lifted to a smooth height field) with a
// parameterisation onto the same rectangle: the identity, or (warped) a smooth bijective warp
// that moves vertices along the sides too.
struct GridCase {
  TriMesh mesh;
  std::vector<Eigen::Vector2d> uv;
  Box2 domain;
  std::array<std::vector<int>, 4> sides;
};
GridCase make_grid_case(int nx, int ny, double width, double height, bool lifted, bool warped);

// Every node's parameter lies in its node_triangle (up to rounding) and its position is the
// barycentric interpolation there (interior nodes) or on the boundary polyline (border nodes).
void check_nodes_in_their_triangles(const GridCase& c, const QuadMesh& q);

// Structured, manifold, valence-4 interior, border nodes on the boundary polyline, corners at
// the corner vertices, and (unless `check_orientation` is false) quads oriented like the input
// faces under each of their nodes.
void check_structured(const GridCase& c, const QuadMesh& q, bool check_orientation = true);

}  // namespace otquad::testing
