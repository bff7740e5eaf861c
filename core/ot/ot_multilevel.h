#pragma once
// Private to core/ot: the coarse-to-fine hierarchy of the multilevel OT solve (Merigot 2011,
// Levy 2015): a coarse level is an evenly spread subsample of the finer level's points carrying
// the aggregated masses; its solved weights are prolonged back onto the finer points.
#include <vector>

#include <Eigen/Core>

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
