#pragma once
// Parameter positions from the discrete Brenier potential, a smoother alternative to power-cell
// centroids (see the .cpp for why).
#include <vector>

#include <Eigen/Core>

#include "core/mesh/tri_mesh.h"

namespace otquad {

// x_i = y_i - grad(w)(y_i) / 2, the gradient of the inverse Brenier map u*(y) = (|y|^2 - w(y))/2
// at each site, with grad w from a least-squares quadratic fit of the weights over the site's
// two-ring in `mesh` (sites are mesh vertices; weights as in OtResult).
std::vector<Eigen::Vector2d> brenier_positions(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& sites,
                                               const std::vector<double>& weights);

}  // namespace otquad
