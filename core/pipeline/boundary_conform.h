#pragma once
// After OT the vertices sit at their power-cell centroids, so boundary vertices end up about half
// a cell inside the domain. These put the parameterisation back into a boundary-conforming,
// untangled state before the grid is pulled back (algorithm notes B.5).
#include <array>
#include <vector>

#include <Eigen/Core>

#include "core/common/box2.h"
#include "core/mesh/tri_mesh.h"

namespace otquad {

// Corners onto the domain corners, side vertices onto their sides in strictly monotone order,
// interior vertices clamped into the domain. sides[k] runs from corner k to corner k+1.
void snap_to_domain_boundary(std::vector<Eigen::Vector2d>& uv, const Box2& domain,
                             const std::array<std::vector<int>, 4>& sides);

// The disk's version: boundary vertices (`boundary`, counter-clockwise loop order) radially onto
// the circle with strictly increasing angle (the first keeps its angle), other vertices pulled
// inside the circle.
void snap_to_circle(std::vector<Eigen::Vector2d>& uv, const std::vector<int>& boundary,
                    const Eigen::Vector2d& center, double radius);

struct UntangleResult {
  int inverted_before = 0;  // faces not strictly counter-clockwise, checked exactly
  int inverted_after = 0;
  int rounds = 0;
};

// Moves interior vertices of inverted faces towards the centroid of their one-ring, a few rounds,
// re-checking exactly; boundary vertices stay. `is_boundary` per vertex.
UntangleResult untangle(const TriMesh& mesh, const std::vector<char>& is_boundary,
                        std::vector<Eigen::Vector2d>& uv, int max_rounds = 100);

}  // namespace otquad
