#pragma once
// Exact orientation checks of a planar parameterisation (CGAL's exact predicates).
#include <array>
#include <vector>

#include <Eigen/Core>

namespace otquad {

// +1 counter-clockwise, -1 clockwise, 0 collinear; exact for the given doubles (a non-finite
// coordinate gives 0).
int orient2d_exact(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c);

// Ids of faces whose image is not strictly counter-clockwise (inverted or degenerate).
// Throws InputError("index-out-of-range") when a face names a vertex beyond uv.
std::vector<int> non_positive_faces(const std::vector<std::array<int, 3>>& faces,
                                    const std::vector<Eigen::Vector2d>& uv);

}  // namespace otquad
