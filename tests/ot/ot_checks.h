#pragma once
// Checks shared by the box and polygon OT tests: the area Jacobian against central finite
// differences, and a solved problem against its own definition.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include <Eigen/Dense>

#include "core/common/convex_domain.h"
#include "core/ot/power_diagram.h"
#include "core/ot/semi_discrete_ot.h"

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

// Converged, every cell non-empty, areas summing to the domain's, every cell within `tolerance` of
// its normalised mass, recomputed from the weights. Returns the worst relative cell error.
inline double check_ot_solution(const OtProblem& problem, const OtResult& result, double tolerance) {
  REQUIRE(result.converged);
  const double total = std::accumulate(problem.masses.begin(), problem.masses.end(), 0.0);
  const PowerCells cells = compute_power_cells(problem.points, result.weights, problem.domain, false);
  CHECK(cells.empty_cells == 0);
  const double area = std::accumulate(cells.areas.begin(), cells.areas.end(), 0.0);
  CHECK(std::abs(area - problem.domain.area()) <= 1e-12 * problem.domain.area());
  double worst = 0;
  for (std::size_t i = 0; i < problem.points.size(); ++i) {
    CHECK(cells.areas[i] > 0);
    const double target = problem.masses[i] * problem.domain.area() / total;
    worst = std::max(worst, std::abs(cells.areas[i] - target) / target);
  }
  CHECK(worst <= tolerance * (1 + 1e-9));
  return worst;
}

}  // namespace otquad::testing
