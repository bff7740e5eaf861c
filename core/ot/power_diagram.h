#pragma once
// Power diagram of weighted points clipped to a convex domain (a box or polygon): cell areas, centroids and the Hessian
// of the OT energy, from CGAL's regular triangulation (exact predicates) and per-cell clipping.
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "core/common/convex_domain.h"

namespace otquad {

struct PowerCells {
  std::vector<double> areas;               // |W_i cap domain|; 0 for hidden (empty) cells
  std::vector<Eigen::Vector2d> centroids;  // of W_i cap domain (y_i for empty cells)
  // J_ij = d area_i / d w_j = -|f_ij| / (2 |y_i - y_j|) for neighbours (f_ij the shared facet
  // inside the domain), J_ii = -sum_j J_ij: a weighted graph Laplacian, symmetric positive
  // semi-definite; the Newton step solves J d = nu - area.
  Eigen::SparseMatrix<double> area_jacobian;
  int empty_cells = 0;
};

// `with_jacobian` false skips the matrix (line-search trials).
PowerCells compute_power_cells(const std::vector<Eigen::Vector2d>& points,
                               const std::vector<double>& weights, const ConvexDomain& domain,
                               bool with_jacobian);

}  // namespace otquad
