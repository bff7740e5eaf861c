#pragma once
// Private to core/ot: a power-diagram evaluator that keeps its per-point state (spatial order,
// buffers) across evaluations with different weights, so the Newton loop does not re-sort or
// re-allocate. CGAL stays inside power_diagram.cpp (pimpl) to keep compile times low.
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "core/common/box2.h"

namespace otquad::detail {

// Result of one evaluation. The neighbour graph is the regular triangulation's (each point's
// neighbours sorted ascending, CSR); `coefficients[k]` = |f_ij| / (2 |y_i - y_j|) for the slot
// k = (i, neighbours[k]) and is exactly symmetric (both slots of an edge hold the same value).
struct PowerEvaluation {
  std::vector<double> areas;
  std::vector<Eigen::Vector2d> centroids;
  int empty_cells = 0;   // hidden points + cells of zero area inside the domain
  int hidden_points = 0;
  std::vector<int> offsets;     // size n + 1
  std::vector<int> neighbours;  // size offsets[n]
  std::vector<double> coefficients;
};

class PowerDiagramEngine {
 public:
  // `points` must be distinct and inside `domain` (checked by the caller).
  PowerDiagramEngine(const std::vector<Eigen::Vector2d>& points, const Box2& domain);
  ~PowerDiagramEngine();
  PowerDiagramEngine(const PowerDiagramEngine&) = delete;
  PowerDiagramEngine& operator=(const PowerDiagramEngine&) = delete;

  // Power diagram for `weights` (w_i, same convention as OtResult::weights), clipped to the
  // domain. `out` is reused between calls to avoid re-allocation.
  void evaluate(const std::vector<double>& weights, PowerEvaluation& out);

  // Cumulative wall time of all evaluations so far.
  double triangulation_seconds() const { return triangulation_seconds_; }
  double integration_seconds() const { return integration_seconds_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double triangulation_seconds_ = 0;
  double integration_seconds_ = 0;
};

// d area_i / d w_j as a full symmetric n x n matrix (see PowerCells::area_jacobian).
Eigen::SparseMatrix<double> assemble_area_jacobian(const PowerEvaluation& evaluation);

}  // namespace otquad::detail
