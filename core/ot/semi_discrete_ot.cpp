#include "core/ot/semi_discrete_ot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>

#include "core/common/errors.h"
#include "core/common/timer.h"
#include "core/ot/coincident_points.h"
#include "core/ot/newton_system.h"
#include "core/ot/ot_multilevel.h"
#include "core/ot/power_diagram_engine.h"

namespace otquad {
namespace {

using detail::PowerDiagramEngine;
using detail::PowerEvaluation;

std::string point_text(const Eigen::Vector2d& p) {
  return "(" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ")";
}

void validate_domain(const ConvexDomain& domain) {
  if (!domain.is_box()) {
    if (const auto defect = convex_polygon_defect(domain.polygon_vertices()))
      throw InputError("ot-bad-domain", "the OT domain polygon is not convex: " + defect->message);
    return;
  }
  const Box2& box = domain.bounds();
  if (!(std::isfinite(box.lo.x()) && std::isfinite(box.lo.y()) && std::isfinite(box.hi.x()) &&
        std::isfinite(box.hi.y()) && box.width() > 0 && box.height() > 0))
    throw InputError("ot-bad-domain", "the OT domain must be a finite rectangle of positive area");
}

struct Errors {
  double max_rel = 0, l1_rel = 0, gradient_norm = 0, min_cell_over_target = 0;
};

Errors measure(const std::vector<double>& areas, const std::vector<double>& nu) {
  Errors e;
  e.min_cell_over_target = HUGE_VAL;
  double l1 = 0, total = 0, g2 = 0;
  for (std::size_t i = 0; i < nu.size(); ++i) {
    const double diff = areas[i] - nu[i];
    e.max_rel = std::max(e.max_rel, std::abs(diff) / nu[i]);
    e.min_cell_over_target = std::min(e.min_cell_over_target, areas[i] / nu[i]);
    l1 += std::abs(diff);
    total += nu[i];
    g2 += diff * diff;
  }
  e.l1_rel = l1 / total;
  e.gradient_norm = std::sqrt(g2);
  return e;
}

// Masses scaled to sum to `area`; the rounding residue goes to the largest one.
std::vector<double> normalised(std::vector<double> nu, double area) {
  const double total = std::accumulate(nu.begin(), nu.end(), 0.0);
  for (double& m : nu) m *= area / total;
  const double residue = area - std::accumulate(nu.begin(), nu.end(), 0.0);
  *std::max_element(nu.begin(), nu.end()) += residue;
  return nu;
}

// Damped Newton on one level's points. `start` evaluates the starting weights; `run` iterates.
class NewtonLevel {
 public:
  NewtonLevel(const std::vector<Eigen::Vector2d>& points, const ConvexDomain& domain, std::vector<double> nu,
              bool frozen_factor)
      : engine_(points, domain), nu_(std::move(nu)), n_(static_cast<int>(nu_.size())), system_(frozen_factor) {}

  // Evaluates `weights` as the start; false (and nothing kept) when a cell is empty.
  bool start(std::vector<double> weights) {
    engine_.evaluate(weights, current_);
    ++evaluations_;
    if (current_.empty_cells > 0) return false;
    weights_ = std::move(weights);
    errors_ = measure(current_.areas, nu_);
    initial_error_ = errors_.max_rel;
    // KMT's admissibility floor: every cell keeps at least half the smaller of its initial size
    // and the smallest target.
    eps0_ = 0.5 * std::min(*std::min_element(nu_.begin(), nu_.end()),
                           *std::min_element(current_.areas.begin(), current_.areas.end()));
    return true;
  }
  int empty_cells() const { return current_.empty_cells; }

  // Iterates until max error <= tolerance (true), max_iterations (false) or the precision floor
  // (false, stalled_). `on_step` gets each accepted iteration's record.
  template <class OnStep>
  bool run(double tolerance, int max_iterations, const Timer& clock, std::stop_token stop, OnStep&& on_step) {
    std::vector<double> rhs(n_), direction, trial_weights(n_);
    double alpha_prev = 0.5;
    // Until the first full step, aim at the log of the areas (see log_area_residual).
    bool log_phase = true;
    while (errors_.max_rel > tolerance) {
      throw_if_stopped(stop);
      if (iterations_ >= max_iterations) return false;
      ++iterations_;

      if (log_phase)
        log_area_residual(rhs);
      else
        for (int i = 0; i < n_; ++i) rhs[i] = nu_[i] - current_.areas[i];
      Timer solve_timer;
      // Inexact Newton (PCG with a frozen factor). Full steps: the linear model's next error need
      // not beat error^2 (quadratic convergence) nor a quarter of the tolerance. Damped steps:
      // |r|_2 <= |g|_2 / 100 keeps the direction close to Newton's. Measured (load ~12, process
      // CPU s, random 20k points with a 1e4 mass bump / Alex / face103k): no PCG on damped steps
      // 4.3 / 1.0 / -, |r| <= |g| / 10 5.5 / 0.65 / 7.5 (twice the iterations on the bump: the
      // direction's error sits in the small cells), |r| <= |g| / 100 3.4 / 0.61 / 6.8. A max-norm
      // target relative to the error let PCG stop after one iteration with a poor direction on
      // damped steps: no convergence on Alex.
      // Far from the solution (steps below 1/4) the admissible step is set by the smallest cells,
      // where an inexact direction errs most: factorise. On 3000 random points in a disk with a
      // 1e4 mass bump, PCG there kept the steps near 1/256 for over 200 iterations (exact: 125).
      detail::NewtonSystem::Accuracy accuracy;
      if (alpha_prev == 1.0)
        accuracy.max_relative = std::max(0.25 * tolerance, std::min(0.1, errors_.max_rel) * errors_.max_rel);
      else
        accuracy.l2_relative = 0.01;
      if (alpha_prev < 0.25) system_.refactorize_next();
      const bool solved = system_.solve(current_, rhs, nu_, accuracy, direction, stop);
      factor_seconds_ += solve_timer.seconds();
      if (!solved)
        throw SolverError("ot", "the Newton system could not be factorised at iteration " +
                                    std::to_string(iterations_) + " (max relative error " +
                                    std::to_string(errors_.max_rel) + ")");

      // Damped Newton (KMT 2019, Algorithm 1): start from twice the last accepted step, halve
      // until every cell stays above eps0 and the gradient norm decreases enough. Starting every
      // line search from 1 was tried: on face103k 14 instead of 16 iterations but 3-6 rejected
      // trials per damped iteration (the admissible step really only doubles per iteration), on
      // Alex and random 5k no fewer iterations; a net loss.
      double alpha = first_trial_step(std::min(1.0, 2.0 * alpha_prev), rhs);
      int halvings = 0, empty_met = 0;
      constexpr int kMaxHalvings = 30;
      // The log step is a heuristic: when its line search gets nowhere, fall back to KMT's own
      // direction (aphrodite_56k with a 9:1 bump: no admissible log step at iteration 3).
      constexpr int kMaxLogHalvings = 10;
      bool abandon_log_step = false;
      while (true) {
        throw_if_stopped(stop);  // a trial costs an evaluation: 50 ms at 100k points
        for (int i = 0; i < n_; ++i) trial_weights[i] = weights_[i] + alpha * direction[i];
        engine_.evaluate(trial_weights, trial_, /*reject_hidden=*/true);
        ++evaluations_;
        empty_met += trial_.empty_cells;
        const double min_area = *std::min_element(trial_.areas.begin(), trial_.areas.end());
        const Errors trial_errors = measure(trial_.areas, nu_);
        if (trial_.empty_cells == 0 && min_area >= eps0_ &&
            trial_errors.gradient_norm <= (1.0 - 0.5 * alpha) * errors_.gradient_norm) {
          errors_ = trial_errors;
          break;
        }
        if (log_phase && halvings + 1 > kMaxLogHalvings) {
          abandon_log_step = true;
          break;
        }
        if (++halvings > kMaxHalvings) {
          // All cells fine but the error no longer decreases: the double-precision floor of the
          // areas was reached (seen at max error ~3e-6 with L1 ~2e-12 for 50k points and mass
          // ratio 1e4). Report it as "not converged" rather than as a broken solve.
          if (trial_.empty_cells == 0 && min_area >= eps0_ && errors_.l1_rel <= 1e-9) {
            stalled_ = true;
            return false;
          }
          throw SolverError("ot", "line search found no admissible step at Newton iteration " +
                                      std::to_string(iterations_) + " after " + std::to_string(kMaxHalvings) +
                                      " halvings (max relative error " + std::to_string(errors_.max_rel) + ")");
        }
        alpha *= 0.5;
      }
      if (abandon_log_step) {
        log_phase = false;
        --iterations_;  // the iteration is redone with the plain residual
        system_.refactorize_next();
        continue;
      }
      // An inexact (PCG) direction that did not let the damped step grow, or cost a full step,
      // is not trusted twice: without this, damped PCG steps on a mass ratio of 2e4 stalled at
      // tiny steps for 200 iterations.
      if (system_.last_was_pcg() && alpha < 1.0 && alpha <= alpha_prev) system_.refactorize_next();
      alpha_prev = alpha;
      // Near the solution the plain residual: its PCG accuracy targets are the tuned ones, and the
      // log step measured no faster there (face103k: the same 10 iterations kept to the end).
      // "Near" is a full step that left every cell within kLogPhaseExitError of its target: on
      // face103k the first full step leaves a max error of 0.97 (cells at 0.026 of their target),
      // and the plain residual's next full step raised it to 4.0 and needed a halved step and a
      // factorisation after it; staying with the log step there: 12 instead of 13 evaluations,
      // 3 instead of 4 factorisations. Alex and aphrodite56k: the same iterations.
      constexpr double kLogPhaseExitError = 0.5;
      if (alpha == 1.0 && errors_.max_rel < kLogPhaseExitError) log_phase = false;
      weights_.swap(trial_weights);
      std::swap(current_, trial_);

      OtIteration record;
      record.iteration = iterations_;
      record.max_rel_error = errors_.max_rel;
      record.l1_rel_error = errors_.l1_rel;
      record.step = alpha;
      record.halvings = halvings;
      record.min_cell_over_target = errors_.min_cell_over_target;
      record.empty_cells = empty_met;
      record.seconds = clock.seconds();
      on_step(record, current_.centroids);
    }
    return true;
  }

  const std::vector<double>& weights() const { return weights_; }
  const std::vector<double>& nu() const { return nu_; }
  const PowerEvaluation& current() const { return current_; }
  double max_rel_error() const { return errors_.max_rel; }
  double initial_error() const { return initial_error_; }
  int iterations() const { return iterations_; }
  int evaluations() const { return evaluations_; }
  bool stalled() const { return stalled_; }
  void add_times(OtResult& result) const {
    result.triangulation_seconds += engine_.triangulation_seconds();
    result.integration_seconds += engine_.integration_seconds();
    result.factorization_seconds += factor_seconds_;
    const detail::NewtonSolveStats& linear = system_.stats();
    result.analyses += linear.analyses;
    result.factorizations += linear.factorizations;
    result.pcg_solves += linear.pcg_solves;
    result.pcg_iterations += linear.pcg_iterations;
    result.analysis_seconds += linear.analysis_seconds;
    result.solve_seconds += linear.solve_seconds;
    result.triangulation_rebuilds += engine_.rebuilds();
    result.evaluations += evaluations_;
  }

 private:
  // The line search's first trial: `alpha`, halved while the linear model A + alpha J d (J d =
  // rhs) predicts some cell to shrink below kMinPredictedRatio of its area, i.e. past zero: the
  // area is convex along the step, so the linear model overstates shrinking, but such trials hide
  // or empty cells and are rejected. Measured over all damped trials of Alex, face103k and
  // aphrodite56k: every trial with a predicted ratio <= -0.33 was rejected, every one >= -0.27
  // that was rejected was so for other reasons. It saved 3 of 10 evaluations on Alex, 3 of 16 on
  // face103k and 4 of 17 on aphrodite56k, with the same iterations. It never goes below
  // kMinPredictedStep: a single far-off cell must not force a tiny step the trials would not.
  double first_trial_step(double alpha, const std::vector<double>& rhs) const {
    constexpr double kMinPredictedRatio = -0.3, kMinPredictedStep = 1.0 / 64;
    double worst = 0;
    for (int i = 0; i < n_; ++i) worst = std::min(worst, rhs[i] / current_.areas[i]);
    while (alpha > kMinPredictedStep && 1.0 + alpha * worst < kMinPredictedRatio) alpha *= 0.5;
    return alpha;
  }

  // rhs_i = A_i (log(nu_i / A_i) + c): J d = rhs is Newton's step for log A = log nu, whose
  // linear model cannot ask a cell to grow by nu_i / A_i = 1e3 in one step as the plain residual
  // nu - A does (the step then hides the neighbours and the line search halves it down to 1/256).
  // c makes the rhs sum to zero as J's columns do (total area is fixed), so the dropped last row
  // is consistent. Measured (load ~11, Newton its / evaluations, first full step at iteration 5 instead
  // of 10): face103k 15/25 -> 10/16, Alex 9/13 -> 6/10. Tried and lost: clamping the log
  // ratio to +-3 (face103k: no admissible step at iteration 3), plain residual for shrinking
  // cells (not a sufficient-decrease direction for |nu - A|: 30 halvings at iteration 1),
  // starting log-step line searches at alpha = 1 (2 more rejected trials, same iterations).
  void log_area_residual(std::vector<double>& rhs) const {
    const std::vector<double>& a = current_.areas;
    double weighted = 0, total = 0;
    for (int i = 0; i < n_; ++i) {
      rhs[i] = std::log(nu_[i] / a[i]);
      weighted += a[i] * rhs[i];
      total += a[i];
    }
    const double shift = -weighted / total;
    for (int i = 0; i < n_; ++i) rhs[i] = a[i] * (rhs[i] + shift);
  }

  PowerDiagramEngine engine_;
  std::vector<double> nu_;
  int n_;
  detail::NewtonSystem system_;
  PowerEvaluation current_, trial_;
  std::vector<double> weights_;
  Errors errors_;
  double eps0_ = 0, initial_error_ = 0, factor_seconds_ = 0;
  int iterations_ = 0, evaluations_ = 0;
  bool stalled_ = false;
};

// Start of a finer level from prolonged weights: w = (1 - t) * prolonged, with more of the Voronoi
// lift (t = 1: w = 0, always admissible) while some cell is empty. Measured (Alex, 21k points):
// even the exact fine solution, restricted to the coarse points and prolonged back, leaves 6% of
// the fine cells empty and an L1 error of 0.57, because the fine weights carry a discrete part of
// the order of a fine cell's area that no smooth fit reproduces; t = 0.25 still leaves 5% empty.
// Lifting each empty point's weight just above the envelope of the others at its site (rounds
// until none is empty) was tried and made it worse: on Alex the prolonged weights are off by up
// to 200 x h^2 near the point cloud's boundary (the transport into the domain's margin is a
// boundary layer no fit follows), so a lifted cell is bounded by only one or two neighbours and
// grows into a wedge that hid 85 cells per lifted point (10% empty -> 98% empty after one round).
// Returns the blend used.
double start_from_prolongation(NewtonLevel& level, const std::vector<double>& prolonged) {
  for (double t : {0.0, 0.25, 0.5, 1.0}) {
    std::vector<double> w(prolonged.size(), 0.0);
    if (t < 1.0)
      for (std::size_t i = 0; i < w.size(); ++i) w[i] = (1.0 - t) * prolonged[i];
    if (level.start(std::move(w))) return t;
  }
  throw SolverError("ot", std::to_string(level.empty_cells()) + " Voronoi cells are empty at the start");
}

// A level's summary once its Newton iterations are over (`record` has points and blend set).
OtLevel finished_level(OtLevel record, const NewtonLevel& newton, bool converged, double seconds) {
  record.iterations = newton.iterations();
  record.evaluations = newton.evaluations();
  record.initial_max_rel_error = newton.initial_error();
  record.max_rel_error = newton.max_rel_error();
  record.converged = converged;
  record.seconds = seconds;
  return record;
}

}  // namespace

void validate_ot_problem(const OtProblem& problem) {
  const ConvexDomain& domain = problem.domain;
  validate_domain(domain);
  const std::size_t n = problem.points.size();
  if (n == 0) throw InputError("ot-no-points", "the OT problem has no points");
  if (problem.masses.size() != n)
    throw InputError("ot-size-mismatch", std::to_string(n) + " points but " +
                                             std::to_string(problem.masses.size()) + " masses");
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& p = problem.points[i];
    if (!(std::isfinite(p.x()) && std::isfinite(p.y())))
      throw InputError("ot-bad-point", "point " + std::to_string(i) + " is not finite");
    if (!domain.contains(p))
      throw InputError("ot-point-outside", "point " + std::to_string(i) + " " + point_text(p) +
                                               " lies outside the domain");
    const double m = problem.masses[i];
    if (!(std::isfinite(m) && m > 0))
      throw InputError("ot-bad-mass", "mass " + std::to_string(i) + " is " + std::to_string(m) +
                                          " (masses must be finite and > 0)");
  }
  if (const auto pair = find_coincident_points(problem.points, coincidence_distance(domain))) {
    char distance[32];
    std::snprintf(distance, sizeof distance, "%.3g", pair->distance);
    throw InputError("ot-duplicate-point",
                     "points " + std::to_string(pair->a) + " and " + std::to_string(pair->b) + " at " +
                         point_text(problem.points[pair->a]) + " lie " + distance +
                         " apart, too close for the power diagram to give them separate cells; merge them "
                         "(adding their masses) or move one");
  }
}

OtResult solve_semi_discrete_ot(const OtProblem& problem, const OtOptions& options, const ProgressSink& progress,
                                std::stop_token stop, const OtIterationHook& on_iteration) {
  Timer timer;
  validate_ot_problem(problem);
  const int n = static_cast<int>(problem.points.size());
  const double domain_area = problem.domain.area();
  OtResult result;

  // Hierarchy: hierarchy[0] is the input; each further entry is the next coarser level.
  constexpr int kRatio = 8;
  std::vector<detail::CoarseLevel> coarse;  // coarse[l] is coarser than level l (points of level l+1)
  if (options.multilevel) {
    const std::vector<Eigen::Vector2d>* points = &problem.points;
    const std::vector<double>* masses = &problem.masses;
    while (static_cast<int>(points->size()) >= kRatio * std::max(options.coarsest_points, 1)) {
      coarse.push_back(detail::coarsen(*points, *masses, kRatio));
      points = &coarse.back().points;
      masses = &coarse.back().masses;
    }
  }

  // Coarsest to finest; `prolonged` carries the weights down.
  std::vector<double> prolonged;
  const double coarse_tolerance = std::max(options.tolerance, options.coarse_tolerance);
  for (int l = static_cast<int>(coarse.size()); l >= 1; --l) {
    throw_if_stopped(stop);
    Timer level_timer;
    const detail::CoarseLevel& level = coarse[l - 1];
    NewtonLevel newton(level.points, problem.domain, normalised(level.masses, domain_area), options.frozen_factor);
    OtLevel record;
    record.points = static_cast<int>(level.points.size());
    if (prolonged.empty()) {
      if (!newton.start(std::vector<double>(level.points.size(), 0.0)))
        throw SolverError("ot", std::to_string(newton.empty_cells()) + " Voronoi cells are empty at the start");
    } else {
      record.blend = start_from_prolongation(newton, prolonged);
    }
    bool converged = false;
    try {
      converged = newton.run(coarse_tolerance, options.max_iterations, timer, stop,
                             [](const OtIteration&, const std::vector<Eigen::Vector2d>&) {});
    } catch (const SolverError&) {
      // A coarse level that fails only loses its head start: its current weights (all cells
      // non-empty) are still a valid start for the finer level.
    }
    newton.add_times(result);
    const std::vector<Eigen::Vector2d>& finer = l >= 2 ? coarse[l - 2].points : problem.points;
    prolonged = detail::prolong_weights(level.points, newton.weights(), newton.current().offsets,
                                        newton.current().neighbours, finer, level.parent);
    result.levels.push_back(finished_level(record, newton, converged, level_timer.seconds()));
  }

  Timer level_timer;
  NewtonLevel newton(problem.points, problem.domain, normalised(problem.masses, domain_area), options.frozen_factor);
  OtLevel record;
  record.points = n;
  if (prolonged.empty()) {
    if (!newton.start(std::vector<double>(n, 0.0)))
      throw SolverError("ot", std::to_string(newton.empty_cells()) + " Voronoi cells are empty at the start");
  } else {
    record.blend = start_from_prolongation(newton, prolonged);
  }
  result.initial_max_rel_error = newton.initial_error();
  report_progress(progress, {"ot", 0, newton.initial_error()});
  auto finish = [&](bool converged) {
    newton.add_times(result);
    result.converged = converged;
    result.stalled = newton.stalled();
    result.weights = newton.weights();
    result.areas = newton.current().areas;
    result.centroids = newton.current().centroids;
    result.seconds = timer.seconds();
    result.levels.push_back(finished_level(record, newton, converged, level_timer.seconds()));
    return std::move(result);
  };
  const bool converged = newton.run(options.tolerance, options.max_iterations, timer, stop,
                                    [&](const OtIteration& it, const std::vector<Eigen::Vector2d>& centroids) {
                                      result.trace.push_back(it);
                                      report_progress(progress, {"ot", it.iteration, it.max_rel_error});
                                      if (on_iteration) on_iteration(it, centroids, newton.weights());
                                    });
  return finish(converged);
}

}  // namespace otquad
