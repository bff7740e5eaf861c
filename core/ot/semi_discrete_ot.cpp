#include "core/ot/semi_discrete_ot.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>

#include "core/common/errors.h"
#include "core/common/timer.h"
#include "core/ot/power_diagram_engine.h"

namespace otquad {
namespace {

using detail::PowerDiagramEngine;
using detail::PowerEvaluation;

std::string point_text(const Eigen::Vector2d& p) {
  return "(" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ")";
}

void validate(const OtProblem& problem) {
  const Box2& domain = problem.domain;
  if (!(std::isfinite(domain.lo.x()) && std::isfinite(domain.lo.y()) && std::isfinite(domain.hi.x()) &&
        std::isfinite(domain.hi.y()) && domain.width() > 0 && domain.height() > 0))
    throw InputError("ot-bad-domain", "the OT domain must be a finite rectangle of positive area");
  const std::size_t n = problem.points.size();
  if (n == 0) throw InputError("ot-no-points", "the OT problem has no points");
  if (problem.masses.size() != n)
    throw InputError("ot-size-mismatch", std::to_string(n) + " points but " +
                                             std::to_string(problem.masses.size()) + " masses");
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& p = problem.points[i];
    if (!(std::isfinite(p.x()) && std::isfinite(p.y())))
      throw InputError("ot-bad-point", "point " + std::to_string(i) + " is not finite");
    if (p.x() < domain.lo.x() || p.x() > domain.hi.x() || p.y() < domain.lo.y() || p.y() > domain.hi.y())
      throw InputError("ot-point-outside", "point " + std::to_string(i) + " " + point_text(p) +
                                               " lies outside the domain");
    const double m = problem.masses[i];
    if (!(std::isfinite(m) && m > 0))
      throw InputError("ot-bad-mass", "mass " + std::to_string(i) + " is " + std::to_string(m) +
                                          " (masses must be finite and > 0)");
  }
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  const auto& pts = problem.points;
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return pts[a].x() < pts[b].x() || (pts[a].x() == pts[b].x() && pts[a].y() < pts[b].y());
  });
  for (std::size_t k = 1; k < n; ++k)
    if (pts[order[k]] == pts[order[k - 1]]) {
      const int a = std::min(order[k], order[k - 1]), b = std::max(order[k], order[k - 1]);
      throw InputError("ot-duplicate-point", "points " + std::to_string(a) + " and " + std::to_string(b) +
                                                 " coincide at " + point_text(pts[a]));
    }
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

// The Jacobian with the last point's row and column deleted (its weight stays fixed: the
// energy is invariant under adding a constant to all weights), lower triangle only, in CSC.
// CHOLMOD's symbolic analysis is kept while the sparsity pattern (the triangulation's graph)
// does not change; only the numerical factorisation is redone.
class NewtonSystem {
 public:
  // Solves J d = rhs with d[n-1] = 0. Returns false when the factorisation fails.
  bool solve(const PowerEvaluation& evaluation, const std::vector<double>& rhs, std::vector<double>& d) {
    const int n = static_cast<int>(evaluation.areas.size());
    const int m = n - 1;
    outer_.assign(m + 1, 0);
    inner_.clear();
    values_.clear();
    for (int i = 0; i < m; ++i) {
      double diagonal = 0;
      for (int k = evaluation.offsets[i]; k < evaluation.offsets[i + 1]; ++k)
        diagonal += evaluation.coefficients[k];
      inner_.push_back(i);
      values_.push_back(diagonal);
      for (int k = evaluation.offsets[i]; k < evaluation.offsets[i + 1]; ++k) {
        const int j = evaluation.neighbours[k];
        if (j > i && j < m) {
          inner_.push_back(j);
          values_.push_back(-evaluation.coefficients[k]);
        }
      }
      outer_[i + 1] = static_cast<int>(inner_.size());
    }
    const bool same_pattern = analysed_ && outer_ == analysed_outer_ && inner_ == analysed_inner_;
    Eigen::Map<const Eigen::SparseMatrix<double>> matrix(m, m, static_cast<int>(inner_.size()), outer_.data(),
                                                         inner_.data(), values_.data());
    if (!same_pattern) {
      solver_.analyzePattern(matrix);
      analysed_outer_ = outer_;
      analysed_inner_ = inner_;
      analysed_ = true;
      ++analyses_;
    }
    solver_.factorize(matrix);
    if (solver_.info() != Eigen::Success) return false;
    const Eigen::VectorXd x = solver_.solve(Eigen::Map<const Eigen::VectorXd>(rhs.data(), m));
    if (solver_.info() != Eigen::Success || !x.allFinite()) return false;
    d.assign(n, 0.0);
    for (int i = 0; i < m; ++i) d[i] = x[i];
    return true;
  }
  int analyses() const { return analyses_; }

 private:
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> solver_;
  std::vector<int> outer_, inner_, analysed_outer_, analysed_inner_;
  std::vector<double> values_;
  bool analysed_ = false;
  int analyses_ = 0;
};

}  // namespace

OtResult solve_semi_discrete_ot(const OtProblem& problem, const OtOptions& options, const ProgressSink& progress,
                                std::stop_token stop, const OtIterationHook& on_iteration) {
  Timer timer;
  validate(problem);
  const int n = static_cast<int>(problem.points.size());
  const double domain_area = problem.domain.area();

  // Masses scaled to sum to |domain|; the rounding residue goes to the largest one.
  std::vector<double> nu(problem.masses);
  {
    const double total = std::accumulate(nu.begin(), nu.end(), 0.0);
    for (double& m : nu) m *= domain_area / total;
    const double residue = domain_area - std::accumulate(nu.begin(), nu.end(), 0.0);
    *std::max_element(nu.begin(), nu.end()) += residue;
  }

  OtResult result;
  result.weights.assign(n, 0.0);  // Voronoi start: every cell contains its own site
  PowerDiagramEngine engine(problem.points, problem.domain);
  PowerEvaluation current, trial;
  engine.evaluate(result.weights, current);
  ++result.evaluations;
  if (current.empty_cells > 0)
    throw SolverError("ot", std::to_string(current.empty_cells) + " Voronoi cells are empty at the start");
  Errors errors = measure(current.areas, nu);
  result.initial_max_rel_error = errors.max_rel;
  // KMT's admissibility floor: every cell keeps at least half the smaller of its initial size
  // and the smallest target.
  const double eps0 = 0.5 * std::min(*std::min_element(nu.begin(), nu.end()),
                                     *std::min_element(current.areas.begin(), current.areas.end()));

  NewtonSystem system;
  double factor_seconds = 0;
  std::vector<double> rhs(n), direction, trial_weights(n);
  double alpha_prev = 0.5;
  int iteration = 0;
  auto finish = [&]() {
    result.areas = current.areas;
    result.centroids = current.centroids;
    result.seconds = timer.seconds();
    result.triangulation_seconds = engine.triangulation_seconds();
    result.integration_seconds = engine.integration_seconds();
    result.factorization_seconds = factor_seconds;
    result.analyses = system.analyses();
    return result;
  };
  report_progress(progress, {"ot", 0, errors.max_rel});
  while (errors.max_rel > options.tolerance) {
    throw_if_stopped(stop);
    if (iteration >= options.max_iterations) return finish();
    ++iteration;

    for (int i = 0; i < n; ++i) rhs[i] = nu[i] - current.areas[i];
    Timer solve_timer;
    const bool solved = system.solve(current, rhs, direction);
    factor_seconds += solve_timer.seconds();
    if (!solved)
      throw SolverError("ot", "the Newton system could not be factorised at iteration " + std::to_string(iteration) +
                                  " (max relative error " + std::to_string(errors.max_rel) + ")");

    // Damped Newton (KMT 2019, Algorithm 1): start from twice the last accepted step, halve until
    // every cell stays above eps0 and the gradient norm decreases enough.
    double alpha = std::min(1.0, 2.0 * alpha_prev);
    int halvings = 0, empty_met = 0;
    constexpr int kMaxHalvings = 40;
    while (true) {
      for (int i = 0; i < n; ++i) trial_weights[i] = result.weights[i] + alpha * direction[i];
      engine.evaluate(trial_weights, trial);
      ++result.evaluations;
      empty_met += trial.empty_cells;
      const double min_area = *std::min_element(trial.areas.begin(), trial.areas.end());
      const Errors trial_errors = measure(trial.areas, nu);
      if (trial.empty_cells == 0 && min_area >= eps0 &&
          trial_errors.gradient_norm <= (1.0 - 0.5 * alpha) * errors.gradient_norm) {
        errors = trial_errors;
        break;
      }
      if (++halvings > kMaxHalvings)
        throw SolverError("ot", "line search found no admissible step at Newton iteration " +
                                    std::to_string(iteration) + " after " + std::to_string(kMaxHalvings) +
                                    " halvings (max relative error " + std::to_string(errors.max_rel) + ")");
      alpha *= 0.5;
    }
    alpha_prev = alpha;
    result.weights.swap(trial_weights);
    std::swap(current, trial);

    OtIteration record;
    record.iteration = iteration;
    record.max_rel_error = errors.max_rel;
    record.l1_rel_error = errors.l1_rel;
    record.step = alpha;
    record.halvings = halvings;
    record.min_cell_over_target = errors.min_cell_over_target;
    record.empty_cells = empty_met;
    record.seconds = timer.seconds();
    result.trace.push_back(record);
    report_progress(progress, {"ot", iteration, errors.max_rel});
    if (on_iteration) on_iteration(record, current.centroids);
  }
  result.converged = true;
  return finish();
}

}  // namespace otquad
