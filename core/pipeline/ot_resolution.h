#pragma once
// How many points the OT resolves (spec key solver.ot_points): every vertex, or an evenly spread
// subsample whose solved weights are prolonged to all vertices (core/ot/ot_multilevel.h).
#include <functional>
#include <stop_token>
#include <vector>

#include <Eigen/Core>

#include "core/common/progress.h"
#include "core/mesh/tri_mesh.h"
#include "core/ot/semi_discrete_ot.h"

namespace otquad {

// Default automatic: on meshes with far more vertices than the quads need, the coarse solve keeps
// the quads' density fit, folds and quads' area spread at a fifth of the OT time, though not the
// per-triangle Figure-9 spread (2-4x the full solve's; README, solver.ot_points).
struct OtPoints {
  enum class Mode { all, automatic, count };
  Mode mode = Mode::automatic;
  int count = 0;  // Mode::count: the coarse level's size (>= 1)
};

// The number of points to solve on for `n` vertices and `quad_count` output quads: n, or at most
// n / 2 (coarsening by less than 2 saves too little to give up the exact cell areas for).
// Only the Brenier placement can use a coarse solve (it needs the weights at every vertex, not
// cells); an explicit count with centroids is InputError("invalid-spec").
int ot_points_to_solve(const OtPoints& spec, int n, int quad_count, bool brenier_placement);

// Where the vertices go in the parameter domain: the Brenier rule (brenier_positions.h) or the
// power-cell centroids, after a full solve; the coarse solve's transport map (solve_coarse_ot)
// after a coarse one.
struct Transport {
  OtResult ot;  // of the points solved on: trace (one record per Newton iteration), timings
  std::vector<Eigen::Vector2d> positions;  // one per vertex
  int points = 0;                          // the points the Newton iterations resolved
};

// Called after every accepted Newton step with the positions the vertices would take.
using TransportHook = std::function<void(const OtIteration&, const std::vector<Eigen::Vector2d>& positions)>;

// `problem.points` are `mesh`'s vertices; `points` from ot_points_to_solve (n: a full solve).
Transport transport_vertices(const OtProblem& problem, const TriMesh& mesh, int points, bool brenier_placement,
                             const OtOptions& options, const ProgressSink& progress, std::stop_token stop,
                             const TransportHook& on_iteration);

}  // namespace otquad
