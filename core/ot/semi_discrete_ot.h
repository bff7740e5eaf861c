#pragma once
// Semi-discrete optimal transport from the uniform measure on a rectangle to Dirac masses:
// damped Newton (Kitagawa-Merigot-Thibert 2019) on the convex energy of Gu-Luo-Sun-Yau over
// power diagrams clipped to the domain. Usable on its own (see `otquad ot-solve`).
#include <functional>
#include <stop_token>
#include <vector>

#include <Eigen/Core>

#include "core/common/box2.h"
#include "core/common/progress.h"

namespace otquad {

struct OtProblem {
  Box2 domain;                          // source: uniform density 1 on this rectangle
  std::vector<Eigen::Vector2d> points;  // y_i, distinct
  std::vector<double> masses;           // nu_i > 0; rescaled by the solver to sum to |domain|
};

struct OtOptions {
  double tolerance = 1e-3;  // stop when max_i |area_i - nu_i| / nu_i <= tolerance
  int max_iterations = 200; // Newton iterations
};

// One Newton iteration, as reported in the convergence trace.
struct OtIteration {
  int iteration = 0;
  double max_rel_error = 0;         // after the step
  double l1_rel_error = 0;          // sum |area_i - nu_i| / sum nu_i, after the step
  double step = 0;                  // accepted step length alpha
  int halvings = 0;                 // line-search halvings before acceptance
  double min_cell_over_target = 0;  // min_i area_i / nu_i after the step
  int empty_cells = 0;              // empty/hidden cells met by rejected trials
  double seconds = 0;               // wall time since the solve started
};

struct OtResult {
  bool converged = false;
  std::vector<double> weights;                // w_i: cell i = {x : |x-y_i|^2 - w_i <= |x-y_j|^2 - w_j}
  std::vector<double> areas;                  // |W_i clipped to the domain|
  std::vector<Eigen::Vector2d> centroids;     // of the clipped cells
  std::vector<OtIteration> trace;
  double initial_max_rel_error = 0;           // of the Voronoi start (w = 0)
  int evaluations = 0;                        // power diagrams computed
  double seconds = 0;
  // Wall-time split of `seconds` (cumulative): regular triangulation, cell clipping and
  // integration, Cholesky analysis + factorisation + solves.
  double triangulation_seconds = 0;
  double integration_seconds = 0;
  double factorization_seconds = 0;
  int analyses = 0;                           // symbolic Cholesky analyses (pattern changes)
};

// Called after every accepted Newton step with the current cell centroids (snapshots).
using OtIterationHook =
    std::function<void(const OtIteration&, const std::vector<Eigen::Vector2d>& centroids)>;

// Returns with converged == false after max_iterations (the caller decides). Throws SolverError
// when no step keeps every cell non-empty, InputError for bad problems (duplicate points, points
// outside the domain, non-positive masses), Cancelled when `stop` fires.
OtResult solve_semi_discrete_ot(const OtProblem& problem, const OtOptions& options = {},
                                const ProgressSink& progress = {}, std::stop_token stop = {},
                                const OtIterationHook& on_iteration = {});

}  // namespace otquad
