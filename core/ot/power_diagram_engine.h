#pragma once
// Private to core/ot: a power-diagram evaluator that keeps its per-point state (spatial order,
// buffers) across evaluations with different weights, so the Newton loop does not re-sort or
// re-allocate. CGAL stays inside power_diagram.cpp (pimpl) to keep compile times low.
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "core/common/convex_domain.h"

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
  // `points` must be distinct and inside `domain` (checked by the caller); a polygon domain must
  // be convex and counter-clockwise (convex_polygon_defect).
  PowerDiagramEngine(const std::vector<Eigen::Vector2d>& points, const ConvexDomain& domain);
  ~PowerDiagramEngine();
  PowerDiagramEngine(const PowerDiagramEngine&) = delete;
  PowerDiagramEngine& operator=(const PowerDiagramEngine&) = delete;

  // Power diagram for `weights` (w_i, same convention as OtResult::weights), clipped to the
  // domain. `out` is reused between calls to avoid re-allocation.
  // `reject_hidden`: when a point is hidden, stop after the triangulation (`out` then only has
  // hidden_points = empty_cells > 0 and zero areas): a line-search trial that is rejected anyway.
  // Such a trial may then count 1 hidden point for "at least one": when the flip update from the
  // last triangulation proves a point hidden, it is not rebuilt to count them.
  void evaluate(const std::vector<double>& weights, PowerEvaluation& out, bool reject_hidden = false);

  // Cumulative wall time of all evaluations so far.
  double triangulation_seconds() const { return triangulation_seconds_; }
  double integration_seconds() const { return integration_seconds_; }
  // Evaluations that rebuilt the triangulation (the others flipped the previous one).
  int rebuilds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double triangulation_seconds_ = 0;
  double integration_seconds_ = 0;
};

// Indices of `points` in Hilbert-curve order (CGAL hilbert_sort, median policy: the curve adapts
// to the point density, so every k-th point of this order is an evenly spread subsample).
std::vector<int> hilbert_order(const std::vector<Eigen::Vector2d>& points);

// For each query, the index of its nearest site (Euclidean; ties broken by CGAL). Queries given
// in a spatially coherent order (e.g. Hilbert) make the walk from the previous answer short.
std::vector<int> nearest_sites(const std::vector<Eigen::Vector2d>& sites, const std::vector<Eigen::Vector2d>& queries);

// d area_i / d w_j as a full symmetric n x n matrix (see PowerCells::area_jacobian).
Eigen::SparseMatrix<double> assemble_area_jacobian(const PowerEvaluation& evaluation);

}  // namespace otquad::detail
