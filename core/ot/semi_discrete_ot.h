#pragma once
// Semi-discrete optimal transport from the uniform measure on a convex domain (a rectangle or a
// polygon, e.g. an N-gon standing in for the disk) to Dirac masses:
// damped Newton (Kitagawa-Merigot-Thibert 2019) on the convex energy of Gu-Luo-Sun-Yau over
// power diagrams clipped to the domain. Usable on its own (see `otquad ot-solve`).
#include <functional>
#include <stop_token>
#include <vector>

#include <Eigen/Core>

#include "core/common/convex_domain.h"
#include "core/common/progress.h"

namespace otquad {

struct OtProblem {
  ConvexDomain domain;                  // source: uniform density 1 on this box or convex polygon
  std::vector<Eigen::Vector2d> points;  // y_i, distinct
  std::vector<double> masses;           // nu_i > 0; rescaled by the solver to sum to |domain|
};

struct OtOptions {
  double tolerance = 1e-3;  // stop when max_i |area_i - nu_i| / nu_i <= tolerance
  int max_iterations = 200; // Newton iterations (per level)
  // Coarse-to-fine start (Merigot 2011, Levy 2015): while a level has at least
  // 8 * coarsest_points points, solve first on every 8th point (Hilbert order) with the masses
  // aggregated to the nearest kept point, then prolong its weights (local quadratic fits) as the
  // finer level's start, blended towards w = 0 while a cell is empty. Off by default: on the
  // pipeline's problems the prolonged start leaves 5-10% of the fine cells empty, the blend
  // falls back to (nearly) the Voronoi start and the coarse solves are extra cost (see
  // start_from_prolongation in semi_discrete_ot.cpp). false: one level, Voronoi start.
  bool multilevel = false;
  int coarsest_points = 1000;
  // Undamped Newton steps first try conjugate gradients preconditioned by the last Cholesky
  // factor (of an earlier Jacobian) and factorise only when that converges slowly.
  bool frozen_factor = true;
  // Coarse levels stop at max(tolerance, coarse_tolerance): more accuracy than the prolongation
  // keeps is wasted.
  double coarse_tolerance = 1e-2;
};

// One Newton iteration, as reported in the convergence trace.
struct OtIteration {
  int iteration = 0;
  double max_rel_error = 0;         // after the step
  double l1_rel_error = 0;          // sum |area_i - nu_i| / sum nu_i, after the step
  double step = 0;                  // accepted step length alpha
  int halvings = 0;                 // line-search halvings before acceptance
  double min_cell_over_target = 0;  // min_i area_i / nu_i after the step
  // Empty/hidden cells met by rejected trials; a trial whose flip update proved some point hidden
  // counts 1 (it is not rebuilt to count them).
  int empty_cells = 0;
  double seconds = 0;               // wall time since the solve started
};

// One level of the coarse-to-fine solve, coarsest first; the last one is the input's points.
struct OtLevel {
  int points = 0;
  int iterations = 0;                  // Newton iterations on this level
  int evaluations = 0;                 // power diagrams computed on this level
  double initial_max_rel_error = 0;    // at the level's start (prolonged or Voronoi weights)
  double max_rel_error = 0;            // at the level's end
  double blend = 0;                    // t in w = (1 - t) * prolonged: 0 unless cells were empty; 1 = Voronoi
  bool converged = false;
  double seconds = 0;                  // wall time spent on this level (including its prolongation)
};

struct OtResult {
  bool converged = false;
  std::vector<double> weights;                // w_i: cell i = {x : |x-y_i|^2 - w_i <= |x-y_j|^2 - w_j}
  std::vector<double> areas;                  // |W_i clipped to the domain|; sum = domain.area()
  std::vector<Eigen::Vector2d> centroids;     // of the clipped cells
  // One record per Newton iteration on the input's points (the finest level); the coarse levels
  // are summarised in `levels`.
  std::vector<OtIteration> trace;
  std::vector<OtLevel> levels;
  // At the start of the finest level: of the Voronoi start (w = 0) for a single level, else of the
  // weights prolonged from the coarser level.
  double initial_max_rel_error = 0;
  int evaluations = 0;                        // power diagrams computed, all levels
  double seconds = 0;
  // Wall-time split of `seconds` (cumulative): regular triangulation, cell clipping and
  // integration, Cholesky analysis + factorisation + solves (including PCG).
  double triangulation_seconds = 0;
  double integration_seconds = 0;
  double factorization_seconds = 0;
  int analyses = 0;                           // symbolic Cholesky analyses (pattern changes), all levels
  int factorizations = 0;                     // numeric Cholesky factorisations, all levels
  int pcg_solves = 0;                         // Newton steps solved by PCG with a frozen factor
  int pcg_iterations = 0;                     // including those of PCG attempts that gave up
  double analysis_seconds = 0;                // part of factorization_seconds
  double solve_seconds = 0;                   // triangular solves and PCG: part of factorization_seconds
  int triangulation_rebuilds = 0;             // evaluations that rebuilt the triangulation (others flipped)
  // converged == false because the error stopped decreasing at the floating-point floor of the
  // cell areas (L1 error <= 1e-9 but max error still above the tolerance).
  bool stalled = false;
};

// Called after every accepted Newton step with the current cell centroids and weights (snapshots).
using OtIterationHook = std::function<void(const OtIteration&, const std::vector<Eigen::Vector2d>& centroids,
                                           const std::vector<double>& weights)>;

// Throws InputError when `problem` cannot be solved: a bad domain, no points, sizes that differ,
// a point not finite or outside the domain, a mass not finite and > 0, two points that coincide.
void validate_ot_problem(const OtProblem& problem);

// Returns with converged == false after max_iterations or when stalled at the precision floor
// (the caller decides). Throws SolverError
// when no step keeps every cell non-empty, InputError for bad problems (duplicate points, points
// outside the domain, non-positive masses), Cancelled when `stop` fires.
OtResult solve_semi_discrete_ot(const OtProblem& problem, const OtOptions& options = {},
                                const ProgressSink& progress = {}, std::stop_token stop = {},
                                const OtIterationHook& on_iteration = {});

}  // namespace otquad
