#include "core/pipeline/ot_resolution.h"

#include <algorithm>
#include <string>

#include "core/common/errors.h"
#include "core/ot/ot_multilevel.h"
#include "core/pipeline/brenier_positions.h"

namespace otquad {
namespace {

// Automatic resolution: max(kAllPointsUpTo, kPointsPerQuad x quads) points when that is at most
// half the vertices, else all. Measured at 4000 quads (README, solver.ot_points): 8 per quad kept
// the full solve's density fit, folds and quads' area spread; 4 per quad let aphrodite_sub_221k
// with the 9:1 bump reach min scaled Jacobian -0.85 (full -0.19, 8 per quad -0.34). The floor
// keeps aphrodite_56k whole: solved on 18533 points it folded 8 quads (uniform rho; full 2).
constexpr int kAllPointsUpTo = 30000;
constexpr int kPointsPerQuad = 8;

}  // namespace

int ot_points_to_solve(const OtPoints& spec, int n, int quad_count, bool brenier_placement) {
  switch (spec.mode) {
    case OtPoints::Mode::all:
      return n;
    case OtPoints::Mode::count:
      if (spec.count < 1)
        throw InputError("invalid-spec", "/solver/ot_points: must be >= 1 or \"all\", got " + std::to_string(spec.count));
      if (spec.count < n && !brenier_placement)
        throw InputError("invalid-spec", "/solver/ot_points: a coarse OT needs placement \"brenier\" (centroids "
                                         "need every vertex's cell)");
      return spec.count <= n / 2 ? spec.count : n;
    case OtPoints::Mode::automatic:
      break;
  }
  if (!brenier_placement || n <= kAllPointsUpTo) return n;
  const long wanted = std::max<long>(kAllPointsUpTo, static_cast<long>(kPointsPerQuad) * std::max(quad_count, 1));
  return wanted <= n / 2 ? static_cast<int>(wanted) : n;
}

Transport transport_vertices(const OtProblem& problem, const TriMesh& mesh, int points, bool brenier_placement,
                             const OtOptions& options, const ProgressSink& progress, std::stop_token stop,
                             const TransportHook& on_iteration) {
  Transport out;
  const int n = static_cast<int>(problem.points.size());
  if (points < n) {
    CoarseOtResult coarse = solve_coarse_ot(problem, points, options, progress, stop, on_iteration);
    out.points = static_cast<int>(coarse.picked.size());
    out.ot = std::move(coarse.coarse);
    out.positions = std::move(coarse.positions);
    return out;
  }
  auto placed = [&](const std::vector<Eigen::Vector2d>& centroids, const std::vector<double>& weights) {
    return brenier_placement ? brenier_positions(mesh, problem.points, weights) : centroids;
  };
  OtIterationHook hook;
  if (on_iteration)
    hook = [&](const OtIteration& it, const std::vector<Eigen::Vector2d>& centroids, const std::vector<double>& weights) {
      on_iteration(it, placed(centroids, weights));
    };
  out.ot = solve_semi_discrete_ot(problem, options, progress, stop, hook);
  out.positions = placed(out.ot.centroids, out.ot.weights);
  out.points = n;
  return out;
}

}  // namespace otquad
