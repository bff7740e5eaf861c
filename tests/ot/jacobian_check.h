#pragma once
// Central finite differences of the power-cell areas against the analytic area Jacobian, shared by
// the box and polygon OT tests.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "core/common/convex_domain.h"
#include "core/ot/power_diagram.h"

namespace otquad::testing {

struct JacobianCheck {
  double worst_error = 0;    // max |(A(w + h e_j) - A(w - h e_j))_i / 2h - J_ij|
  double max_diagonal = 0;   // of J
  double min_diagonal = 0;
};

inline JacobianCheck check_area_jacobian(const std::vector<Eigen::Vector2d>& points, const std::vector<double>& w,
                                         const ConvexDomain& domain, double h = 1e-7) {
  const PowerCells cells = compute_power_cells(points, w, domain, true);
  const Eigen::MatrixXd jacobian(cells.area_jacobian);
  JacobianCheck out;
  for (std::size_t j = 0; j < points.size(); ++j) {
    auto plus = w, minus = w;
    plus[j] += h;
    minus[j] -= h;
    const auto a_plus = compute_power_cells(points, plus, domain, false).areas;
    const auto a_minus = compute_power_cells(points, minus, domain, false).areas;
    for (std::size_t i = 0; i < points.size(); ++i)
      out.worst_error = std::max(out.worst_error, std::abs((a_plus[i] - a_minus[i]) / (2 * h) - jacobian(i, j)));
  }
  out.max_diagonal = jacobian.diagonal().maxCoeff();
  out.min_diagonal = jacobian.diagonal().minCoeff();
  return out;
}

}  // namespace otquad::testing
