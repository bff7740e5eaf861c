#include "core/ot/semi_discrete_ot.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>

#include "core/common/errors.h"
#include "core/common/timer.h"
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

void validate(const OtProblem& problem) {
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
// energy is invariant under adding a constant to all weights), upper triangle only, in CSC.
// CHOLMOD's symbolic analysis is kept while the graph's pattern stays inside the analysed one
// (missing entries become explicit zeros); a new pattern is analysed as the union with the old
// one unless that has grown too much, so re-analyses become rare once the diagram settles.
// Ordering: AMD only. CHOLMOD's default also tries METIS on these matrices: 30% fewer flops but
// a 3-5x slower analysis (measured at 100k). Computing one order up front and analysing the
// permuted matrix in natural order was tried (Eigen's AMDOrdering, a geometric nested
// dissection): both gave 6x the fill of CHOLMOD's AMD at 20k points, so it was dropped.
// Eigen's CHOLMOD wrapper, fed straight from our CSC arrays (Eigen's analyzePattern/factorize take
// a SparseMatrix and copied our Map into one each call), and able to re-analyse a changed pattern
// with the fill-reducing order of the previous analysis: the Jacobian's graph changes by a few
// flipped edges between Newton iterations, so the old AMD order stays good and the analysis skips
// AMD (about half of its cost; callgrind, 21k points). A fresh AMD runs when the predicted fill
// has grown by more than 20% over the last AMD analysis.
class NewtonCholmod : public Eigen::CholmodDecomposition<Eigen::SparseMatrix<double>, Eigen::Upper> {
 public:
  NewtonCholmod() {
    setMode(Eigen::CholmodSupernodalLLt);
    cholmod().nmethods = 1;
    cholmod().method[0].ordering = CHOLMOD_AMD;
    cholmod().postorder = 1;
  }
  // Upper triangle of a symmetric m x m matrix in CSC (rows sorted); the arrays must outlive use.
  static cholmod_sparse view(int m, std::vector<int>& outer, std::vector<int>& inner, std::vector<double>& values) {
    cholmod_sparse a{};
    a.nrow = a.ncol = static_cast<std::size_t>(m);
    a.nzmax = inner.size();
    a.p = outer.data();
    a.i = inner.data();
    a.x = values.data();
    a.stype = 1;
    a.itype = CHOLMOD_INT;
    a.xtype = CHOLMOD_REAL;
    a.dtype = CHOLMOD_DOUBLE;
    a.sorted = 1;
    a.packed = 1;
    return a;
  }
  void analyze(cholmod_sparse& a, bool keep_order) {
    std::vector<int> order;
    if (keep_order && m_cholmodFactor && m_cholmodFactor->n == a.nrow && amd_lnz_ > 0)
      order.assign(static_cast<const int*>(m_cholmodFactor->Perm), static_cast<const int*>(m_cholmodFactor->Perm) + a.nrow);
    if (m_cholmodFactor) cholmod_free_factor(&m_cholmodFactor, &cholmod());
    bool fresh = order.empty();
    if (!fresh) {
      cholmod().method[0].ordering = CHOLMOD_GIVEN;
      m_cholmodFactor = cholmod_analyze_p(&a, order.data(), nullptr, 0, &cholmod());
      cholmod().method[0].ordering = CHOLMOD_AMD;
      if (!m_cholmodFactor || cholmod().lnz > 1.2 * amd_lnz_ * static_cast<double>(a.nzmax) / amd_nnz_) {
        if (m_cholmodFactor) cholmod_free_factor(&m_cholmodFactor, &cholmod());
        fresh = true;
      }
    }
    if (fresh) {
      m_cholmodFactor = cholmod_analyze(&a, &cholmod());
      amd_lnz_ = cholmod().lnz;
      amd_nnz_ = static_cast<double>(a.nzmax);
      ++amd_analyses_;
    }
    m_isInitialized = true;
    m_info = m_cholmodFactor ? Eigen::Success : Eigen::NumericalIssue;
    m_analysisIsOk = m_cholmodFactor != nullptr;
    m_factorizationIsOk = false;
  }
  bool factorize(cholmod_sparse& a) {
    if (!m_analysisIsOk) return false;
    cholmod_factorize_p(&a, m_shiftOffset, nullptr, 0, m_cholmodFactor, &cholmod());
    m_info = m_cholmodFactor->minor == m_cholmodFactor->n ? Eigen::Success : Eigen::NumericalIssue;
    m_factorizationIsOk = true;
    return m_info == Eigen::Success;
  }
  int amd_analyses() const { return amd_analyses_; }

 private:
  double amd_lnz_ = 0, amd_nnz_ = 1;
  int amd_analyses_ = 0;
};

class NewtonSystem {
 public:
  // Solves J d = rhs with d[n-1] = 0. Returns false when the factorisation fails.
  bool solve(const PowerEvaluation& evaluation, const std::vector<double>& rhs, std::vector<double>& d) {
    const int n = static_cast<int>(evaluation.areas.size());
    const int m = n - 1;
    // This evaluation's upper-triangular pattern and values (CHOLMOD's supernodal factorisation
    // transposes a lower-stored matrix once more than an upper-stored one).
    outer_.assign(m + 1, 0);
    inner_.clear();
    values_.clear();
    for (int i = 0; i < m; ++i) {
      double diagonal = 0;
      for (int k = evaluation.offsets[i]; k < evaluation.offsets[i + 1]; ++k) {
        diagonal += evaluation.coefficients[k];
        const int j = evaluation.neighbours[k];  // sorted ascending
        if (j < i) {
          inner_.push_back(j);
          values_.push_back(-evaluation.coefficients[k]);
        }
      }
      inner_.push_back(i);
      values_.push_back(diagonal);
      outer_[i + 1] = static_cast<int>(inner_.size());
    }
    if (!analysed_ || !scatter_into_analysed(m)) {
      // Union, or restart when it has grown too much. The old order is kept only for a pattern
      // that changed little: early (damped) iterations move the cells so far that the old AMD order
      // gave 2-4x the fill (Alex), near the solution it stays within 10%.
      new_entries_ = inner_.size();
      if (analysed_) merge_with_analysed(m);
      const bool keep_order = new_entries_ * 50 < inner_.size();
      analysed_outer_ = outer_;
      analysed_inner_ = inner_;
      analysed_values_ = values_;
      cholmod_sparse pattern = NewtonCholmod::view(m, analysed_outer_, analysed_inner_, analysed_values_);
      solver_.analyze(pattern, keep_order);
      analysed_ = true;
      ++analyses_;
    }
    cholmod_sparse matrix = NewtonCholmod::view(m, analysed_outer_, analysed_inner_, analysed_values_);
    if (!solver_.factorize(matrix)) return false;
    const Eigen::VectorXd x = solver_.solve(Eigen::Map<const Eigen::VectorXd>(rhs.data(), m));
    if (solver_.info() != Eigen::Success || !x.allFinite()) return false;
    d.assign(n, 0.0);
    for (int i = 0; i < m; ++i) d[i] = x[i];
    return true;
  }
  int analyses() const { return analyses_; }

 private:
  // Writes values_ onto the analysed pattern; false when the new pattern is not a subset.
  bool scatter_into_analysed(int m) {
    std::fill(analysed_values_.begin(), analysed_values_.end(), 0.0);
    for (int p = 0; p < m; ++p) {
      int a = analysed_outer_[p];
      const int a_end = analysed_outer_[p + 1];
      for (int k = outer_[p]; k < outer_[p + 1]; ++k) {
        while (a < a_end && analysed_inner_[a] < inner_[k]) ++a;
        if (a == a_end || analysed_inner_[a] != inner_[k]) return false;
        analysed_values_[a] = values_[k];
      }
    }
    return true;
  }

  // outer_/inner_/values_ become the union of the new and the analysed pattern (old-only
  // entries as zeros), unless that is more than 25% larger than the new pattern.
  void merge_with_analysed(int m) {
    new_entries_ = 0;
    std::vector<int> outer(m + 1, 0), inner;
    std::vector<double> values;
    inner.reserve(inner_.size() + inner_.size() / 4);
    for (int p = 0; p < m; ++p) {
      int a = analysed_outer_[p], k = outer_[p];
      const int a_end = analysed_outer_[p + 1], k_end = outer_[p + 1];
      while (a < a_end || k < k_end) {
        if (k < k_end && (a == a_end || inner_[k] <= analysed_inner_[a])) {
          if (a < a_end && analysed_inner_[a] == inner_[k])
            ++a;
          else
            ++new_entries_;
          inner.push_back(inner_[k]);
          values.push_back(values_[k++]);
        } else {
          inner.push_back(analysed_inner_[a++]);
          values.push_back(0.0);
        }
      }
      outer[p + 1] = static_cast<int>(inner.size());
    }
    if (inner.size() * 4 > inner_.size() * 5) return;
    outer_.swap(outer);
    inner_.swap(inner);
    values_.swap(values);
  }

  NewtonCholmod solver_;
  std::vector<int> outer_, inner_, analysed_outer_, analysed_inner_;
  std::vector<double> values_, analysed_values_;
  std::size_t new_entries_ = 0;  // of the last merge: entries not in the analysed pattern
  bool analysed_ = false;
  int analyses_ = 0;
};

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
  NewtonLevel(const std::vector<Eigen::Vector2d>& points, const ConvexDomain& domain, std::vector<double> nu)
      : engine_(points, domain), nu_(std::move(nu)), n_(static_cast<int>(nu_.size())) {}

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
    while (errors_.max_rel > tolerance) {
      throw_if_stopped(stop);
      if (iterations_ >= max_iterations) return false;
      ++iterations_;

      for (int i = 0; i < n_; ++i) rhs[i] = nu_[i] - current_.areas[i];
      Timer solve_timer;
      const bool solved = system_.solve(current_, rhs, direction);
      factor_seconds_ += solve_timer.seconds();
      if (!solved)
        throw SolverError("ot", "the Newton system could not be factorised at iteration " +
                                    std::to_string(iterations_) + " (max relative error " +
                                    std::to_string(errors_.max_rel) + ")");

      // Damped Newton (KMT 2019, Algorithm 1): start from twice the last accepted step, halve
      // until every cell stays above eps0 and the gradient norm decreases enough.
      double alpha = std::min(1.0, 2.0 * alpha_prev);
      int halvings = 0, empty_met = 0;
      constexpr int kMaxHalvings = 30;
      while (true) {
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
      alpha_prev = alpha;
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
    result.analyses += system_.analyses();
    result.triangulation_rebuilds += engine_.rebuilds();
    result.evaluations += evaluations_;
  }

 private:
  PowerDiagramEngine engine_;
  std::vector<double> nu_;
  int n_;
  NewtonSystem system_;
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

}  // namespace

OtResult solve_semi_discrete_ot(const OtProblem& problem, const OtOptions& options, const ProgressSink& progress,
                                std::stop_token stop, const OtIterationHook& on_iteration) {
  Timer timer;
  validate(problem);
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
    NewtonLevel newton(level.points, problem.domain, normalised(level.masses, domain_area));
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
    record.iterations = newton.iterations();
    record.evaluations = newton.evaluations();
    record.initial_max_rel_error = newton.initial_error();
    record.max_rel_error = newton.max_rel_error();
    record.converged = converged;
    record.seconds = level_timer.seconds();
    result.levels.push_back(record);
  }

  Timer level_timer;
  NewtonLevel newton(problem.points, problem.domain, normalised(problem.masses, domain_area));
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
    record.iterations = newton.iterations();
    record.evaluations = newton.evaluations();
    record.initial_max_rel_error = newton.initial_error();
    record.max_rel_error = newton.max_rel_error();
    record.converged = converged;
    record.seconds = level_timer.seconds();
    result.levels.push_back(record);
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
