#pragma once
// The coarse-to-fine hierarchy of the multilevel OT solve (Merigot 2011, Levy 2015): a coarse
// level is an evenly spread subsample of the finer level's points carrying the aggregated masses;
// its solved weights are prolonged back onto the finer points. `detail` is private to core/ot;
// solve_coarse_ot is the public use of it: the transport map resolved on fewer points.
#include <functional>
#include <stop_token>
#include <vector>

#include <Eigen/Core>

#include "core/common/progress.h"
#include "core/ot/semi_discrete_ot.h"

namespace otquad {

// The OT solved on a coarse level only, its transport map carried to every point of the problem.
// The fine cells' areas are not solved for, but the map (the gradient of the weights) is resolved
// at the coarse spacing: enough where the map is sampled far more coarsely than the points (a
// quad grid with many vertices per quad).
struct CoarseOtResult {
  OtResult coarse;                         // the solve on the coarse points (trace: one record per Newton iteration)
  std::vector<int> picked;                 // coarse point -> its index in problem.points
  // Per problem point y: y - grad(w)(y) / 2, the Brenier rule of core/pipeline/brenier_positions.h,
  // with grad w from quadratic fits at the coarse points interpolated linearly in between.
  std::vector<Eigen::Vector2d> positions;
};

// Called after every accepted Newton step of the coarse solve with every point's position.
using CoarseOtHook = std::function<void(const OtIteration&, const std::vector<Eigen::Vector2d>& positions)>;

// `coarse_points` >= 1: about that many points (every floor(n / coarse_points)-th point in Hilbert
// order; all of them when coarse_points >= n). Throws InputError when coarse_points < 1 or a
// point is not finite or outside the domain or a mass not finite and > 0, else what
// solve_semi_discrete_ot throws on the coarse problem (SolverError, Cancelled).
CoarseOtResult solve_coarse_ot(const OtProblem& problem, int coarse_points, const OtOptions& options = {},
                               const ProgressSink& progress = {}, std::stop_token stop = {},
                               const CoarseOtHook& on_iteration = {});

}  // namespace otquad

namespace otquad::detail {

struct CoarseLevel {
  std::vector<Eigen::Vector2d> points;  // a subset of the finer level's points
  std::vector<double> masses;           // sum of the finer masses whose nearest coarse point it is
  std::vector<int> parent;              // per finer point: index of its nearest coarse point
  std::vector<int> picked;              // per coarse point: its index among the finer points
};

// Every `ratio`-th point in Hilbert order (median policy, so the subsample follows the point
// density), masses aggregated to the nearest coarse point. Every coarse point is its own
// nearest, so all coarse masses are > 0 and the total is preserved.
CoarseLevel coarsen(const std::vector<Eigen::Vector2d>& points, const std::vector<double>& masses, int ratio);

// Per coarse point, the weighted least-squares quadratic fit of w over its 2-ring (as described
// for prolong_weights below):
// w(y_c + scale z) - w_c = coefficients . (z_x, z_y, z_x^2, z_x z_y, z_y^2).
struct QuadraticFit {
  Eigen::Matrix<double, 5, 1> coefficients = Eigen::Matrix<double, 5, 1>::Zero();
  double scale = 1.0;
};
std::vector<QuadraticFit> quadratic_fits(const std::vector<Eigen::Vector2d>& coarse_points,
                                         const std::vector<double>& coarse_weights, const std::vector<int>& offsets,
                                         const std::vector<int>& neighbours);

// grad w at each coarse point from its fit.
std::vector<Eigen::Vector2d> brenier_gradients(const std::vector<QuadraticFit>& fits);

// `values` at the coarse points interpolated linearly at the fine points over the triangles of
// the coarse graph (a triangulation, CSR with sorted neighbours) around each fine point's parent
// and its neighbours; outside them, extrapolated from the least violated triangle.
std::vector<Eigen::Vector2d> interpolate_linear(const std::vector<Eigen::Vector2d>& coarse_points,
                                                const std::vector<Eigen::Vector2d>& values,
                                                const std::vector<int>& offsets, const std::vector<int>& neighbours,
                                                const std::vector<Eigen::Vector2d>& fine_points,
                                                const std::vector<int>& parent);

// Weights for the finer points from the solved coarse weights: for each coarse point, a weighted
// least-squares quadratic fit of w over its 2-ring in the coarse neighbour graph (`offsets`,
// `neighbours`: CSR, e.g. the coarse regular triangulation), evaluated at the finer points whose
// parent it is. A smooth (quadratic) prolongation keeps the lifted fine points close to convex
// position, so almost all fine cells are non-empty; the caller checks and blends towards w = 0.
// Fewer than 6 usable neighbours fall back to an affine fit, then to the constant.
std::vector<double> prolong_weights(const std::vector<Eigen::Vector2d>& coarse_points,
                                    const std::vector<double>& coarse_weights, const std::vector<int>& offsets,
                                    const std::vector<int>& neighbours, const std::vector<Eigen::Vector2d>& fine_points,
                                    const std::vector<int>& parent);

}  // namespace otquad::detail
