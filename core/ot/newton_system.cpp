#include "core/ot/newton_system.h"

#include <algorithm>
#include <cmath>

#include <cholmod.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/common/progress.h"
#include "core/common/serial_cholmod.h"
#include "core/common/timer.h"
#include "core/linalg/cholmod_view.h"
#include "core/linalg/float_supernodal_factor.h"
#include "core/linalg/huge_page_buffer.h"
#include "core/linalg/lent_factor_values.h"

namespace otquad::detail {
namespace {

// y = J x on the first n-1 rows, with x[n-1] taken as 0; y[n-1] = 0.
void multiply(const PowerEvaluation& e, const std::vector<double>& x, std::vector<double>& y) {
  const int n = static_cast<int>(e.areas.size());
  y.resize(n);
  tbb::parallel_for(tbb::blocked_range<int>(0, n - 1, 4096), [&](const tbb::blocked_range<int>& range) {
    for (int i = range.begin(); i != range.end(); ++i) {
      double sum = 0;
      const double xi = x[i];
      for (int k = e.offsets[i]; k < e.offsets[i + 1]; ++k) {
        const int j = e.neighbours[k];
        sum += e.coefficients[k] * (xi - (j == n - 1 ? 0.0 : x[j]));
      }
      y[i] = sum;
    }
  });
  y[n - 1] = 0;
}

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

double max_relative(const std::vector<double>& r, const std::vector<double>& nu) {
  double worst = 0;
  for (std::size_t i = 0; i + 1 < r.size(); ++i) worst = std::max(worst, std::abs(r[i]) / nu[i]);
  return worst;
}

}  // namespace

struct NewtonSystem::Impl {
  explicit Impl(bool frozen) : frozen_factor(frozen) {
    cholmod_start(&common);
    common.supernodal = CHOLMOD_SUPERNODAL;
    // AMD only. CHOLMOD's default also tries METIS on these matrices: 30% fewer flops but a 3-5x
    // slower analysis (measured at 100k). Computing one order up front and analysing the
    // permuted matrix in natural order was tried (Eigen's AMDOrdering, a geometric nested
    // dissection): both gave 6x the fill of CHOLMOD's AMD at 20k points.
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_AMD;
    common.postorder = 1;
    // Relaxed amalgamation 4x CHOLMOD's default (4, 16, 48 columns): these 2D Laplacians have
    // many tiny supernodes, each a handful of BLAS calls that cost more in call overhead than in
    // flops. Larger supernodes store some explicit zeros but run BLAS at a better rate. Measured
    // on the converged Jacobians (thread CPU s, load ~5): face103k factorisation 0.21 -> 0.12,
    // Alex 0.040 -> 0.024; one triangular solve pair 0.012 -> 0.016 at 103k. Other settings
    // measured within noise of this one at 103k: nrelax (8|32, 64, 192|256) with zrelax up to
    // (0.8, 0.2, 0.1); (0.9, 0.4, 0.2) 7% slower. METIS with the same relaxation factorised in
    // 0.107 s (2.5x fewer flops) but its analysis took 0.48 s instead of 0.06. The price is
    // memory: the factor's values grow from 7.2M to 12.5M doubles at 103k points.
    common.nrelax[0] = 16;
    common.nrelax[1] = 64;
    common.nrelax[2] = 192;
  }
  ~Impl() {
    free_factor();
    if (x_dense) cholmod_free_dense(&x_dense, &common);
    if (y_work) cholmod_free_dense(&y_work, &common);
    if (e_work) cholmod_free_dense(&e_work, &common);
    cholmod_finish(&common);
  }

  void free_factor();
  void lend_values_buffer();
  void assemble_upper(const PowerEvaluation& evaluation);
  bool scatter_into_analysed(int m);
  void analyze();
  bool factorize_current(const PowerEvaluation& evaluation);
  // z = L^-T L^-1 r (first m entries; z[n-1] = 0), by CHOLMOD: only while !factor_rounded.
  void apply_factor(const std::vector<double>& r, std::vector<double>& z);
  // The same with the float copy of L (PCG's preconditioner).
  void apply_preconditioner(const std::vector<double>& r, std::vector<double>& z);
  // PCG from d = 0; true when the residual target was met within `max_iterations`.
  bool pcg(const PowerEvaluation& evaluation, const std::vector<double>& rhs, const std::vector<double>& nu,
           Accuracy accuracy, int max_iterations, std::vector<double>& d, std::stop_token stop);

  bool frozen_factor;
  cholmod_common common{};
  cholmod_factor* factor = nullptr;
  // The numeric values of `factor` (see lend_values_buffer); CHOLMOD never frees it.
  linalg::HugePageBuffer factor_values;
  linalg::FloatSupernodalFactor preconditioner;  // of `factor` while factor_valid and factor_rounded
  // `factor` holds the float values of `preconditioner`, no longer a double factor. Rounded at
  // the first PCG that uses the factor, not after each factorisation: the damped phase of the
  // random series' mass bump factorises at nearly every step (20 factorisations, 4 PCG solves at
  // 134k points) and a rounding pass over 14M values there would be spent for nothing.
  bool factor_rounded = false;
  bool factor_valid = false;   // holds a numeric factorisation of some earlier Jacobian
  bool factor_stale = false;   // PCG with it needed many iterations: refactorise next time
  bool last_was_pcg = false;
  cholmod_dense *x_dense = nullptr, *y_work = nullptr, *e_work = nullptr;
  int m = 0;
  std::vector<int> outer, inner, analysed_outer, analysed_inner;
  std::vector<double> values, analysed_values;
  bool analysed = false;
  std::vector<double> r, z, p, q, b;
  NewtonSolveStats stats;
};

void NewtonSystem::Impl::free_factor() {
  if (!factor) return;
  linalg::reclaim_factor_values(*factor, factor_values);
  cholmod_free_factor(&factor, &common);
}

// Before the first numeric factorisation after an analysis: the supernodal values go into
// `factor_values`, kept across analyses, instead of a fresh block CHOLMOD would allocate (a
// factorisation of a numeric supernodal factor overwrites its values). At 103k points the first
// factorisation after each analysis took 27k page faults, 0.2-0.3 s, on top of 0.14 s of work,
// because the freed block of the previous factor rarely fits the next, slightly larger one. The
// 10% headroom absorbs the growth of the analysed pattern over a solve (6% on face103k).
void NewtonSystem::Impl::lend_values_buffer() {
  if (factor) linalg::lend_factor_values(*factor, factor_values, 0.1);
}

// This evaluation's upper-triangular pattern and values (CHOLMOD's supernodal factorisation
// transposes a lower-stored matrix once more than an upper-stored one).
void NewtonSystem::Impl::assemble_upper(const PowerEvaluation& evaluation) {
  const int n = static_cast<int>(evaluation.areas.size());
  m = n - 1;
  outer.assign(m + 1, 0);
  inner.clear();
  values.clear();
  for (int i = 0; i < m; ++i) {
    double diagonal = 0;
    for (int k = evaluation.offsets[i]; k < evaluation.offsets[i + 1]; ++k) {
      diagonal += evaluation.coefficients[k];
      const int j = evaluation.neighbours[k];  // sorted ascending
      if (j < i) {
        inner.push_back(j);
        values.push_back(-evaluation.coefficients[k]);
      }
    }
    inner.push_back(i);
    values.push_back(diagonal);
    outer[i + 1] = static_cast<int>(inner.size());
  }
}

// Writes `values` onto the analysed pattern; false when the new pattern is not a subset.
bool NewtonSystem::Impl::scatter_into_analysed(int size) {
  std::fill(analysed_values.begin(), analysed_values.end(), 0.0);
  for (int col = 0; col < size; ++col) {
    int a = analysed_outer[col];
    const int a_end = analysed_outer[col + 1];
    for (int k = outer[col]; k < outer[col + 1]; ++k) {
      while (a < a_end && analysed_inner[a] < inner[k]) ++a;
      if (a == a_end || analysed_inner[a] != inner[k]) return false;
      analysed_values[a] = values[k];
    }
  }
  return true;
}

// A fresh AMD analysis of the current pattern whenever it is not inside the analysed one. Two
// ways of keeping analyses were measured and dropped: the union of the old and new patterns (so
// that later patterns would fall inside it) never served a later factorisation on the three
// pipeline problems nor the random 20k/134k series, while it grew the analysed pattern by up to
// 24% and the fill by up to 57% (random 134k with a 1e4 bump: nnz 536k -> 664k, lnz 3.8M ->
// 6.0M) before a restart; and the previous AMD order for a pattern with under 2% new entries
// (skipping AMD) gave 1.3-6x the fill in 14 of 15 tries (Alex: 1.6% new entries, lnz 0.64M ->
// 2.08M), so AMD ran after it anyway: the new edges of flipped quads cross the old order's
// separators. Measured (process CPU, load ~6): random 134k bump at 1e-3 14.8 -> 13.9 s (analysis
// 7.8 -> 6.6 s wall), Alex and face103k within noise.
void NewtonSystem::Impl::analyze() {
  free_factor();
  factor_valid = false;
  cholmod_sparse a = linalg::upper_csc_view(m, analysed_outer, analysed_inner, analysed_values);
  factor = cholmod_analyze(&a, &common);
  analysed = factor != nullptr;
  ++stats.analyses;
}

bool NewtonSystem::Impl::factorize_current(const PowerEvaluation& evaluation) {
  assemble_upper(evaluation);
  if (!analysed || !scatter_into_analysed(m)) {
    Timer timer;
    analysed_outer.swap(outer);
    analysed_inner.swap(inner);
    analysed_values.swap(values);
    analyze();
    stats.analysis_seconds += timer.seconds();
    if (!analysed) return false;
  }
  Timer timer;
  cholmod_sparse a = linalg::upper_csc_view(m, analysed_outer, analysed_inner, analysed_values);
  lend_values_buffer();
  const int ok = cholmod_factorize(&a, factor, &common);
  stats.factorization_seconds += timer.seconds();
  ++stats.factorizations;
  factor_valid = ok && factor->minor == factor->n;
  factor_stale = false;
  factor_rounded = false;
  return factor_valid;
}

void NewtonSystem::Impl::apply_factor(const std::vector<double>& rhs, std::vector<double>& out) {
  b.assign(rhs.begin(), rhs.begin() + m);
  cholmod_dense bd = linalg::column_view(b.data(), static_cast<std::size_t>(m));
  cholmod_solve2(CHOLMOD_A, factor, &bd, nullptr, &x_dense, nullptr, &y_work, &e_work, &common);
  const double* x = static_cast<const double*>(x_dense->x);
  out.resize(m + 1);
  std::copy(x, x + m, out.begin());
  out[m] = 0;
}

void NewtonSystem::Impl::apply_preconditioner(const std::vector<double>& rhs, std::vector<double>& out) {
  out.resize(m + 1);
  preconditioner.apply(rhs.data(), out.data());
  out[m] = 0;
}

// Preconditioned conjugate gradients on the Laplacian restricted to the first m unknowns (SPD:
// the graph is connected), preconditioned by the frozen factor of an earlier Jacobian.
bool NewtonSystem::Impl::pcg(const PowerEvaluation& evaluation, const std::vector<double>& rhs,
                             const std::vector<double>& nu, Accuracy accuracy, int max_iterations,
                             std::vector<double>& d, std::stop_token stop) {
  const int n = m + 1;
  d.assign(n, 0.0);
  r = rhs;
  r[n - 1] = 0;
  const double l2_target = accuracy.l2_relative * std::sqrt(dot(r, r));
  const double max_target = accuracy.max_relative > 0 ? accuracy.max_relative : HUGE_VAL;
  apply_preconditioner(r, z);
  p = z;
  double rz = dot(r, z);
  for (int k = 1; k <= max_iterations; ++k) {
    throw_if_stopped(stop);
    ++stats.pcg_iterations;
    multiply(evaluation, p, q);
    const double pq = dot(p, q);
    if (!(pq > 0)) return false;
    const double alpha = rz / pq;
    for (int i = 0; i < n; ++i) {
      d[i] += alpha * p[i];
      r[i] -= alpha * q[i];
    }
    if ((accuracy.l2_relative <= 0 || dot(r, r) <= l2_target * l2_target) && max_relative(r, nu) <= max_target) {
      // Slow convergence means the factor no longer resembles the Jacobian: the next step
      // factorises instead of paying for many more iterations.
      factor_stale = k > max_iterations / 2;
      return true;
    }
    apply_preconditioner(r, z);
    const double rz_next = dot(r, z);
    const double beta = rz_next / rz;
    rz = rz_next;
    for (int i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
  }
  return false;
}

NewtonSystem::NewtonSystem(bool frozen_factor) : impl_(std::make_unique<Impl>(frozen_factor)) {}
NewtonSystem::~NewtonSystem() = default;

const NewtonSolveStats& NewtonSystem::stats() const { return impl_->stats; }
bool NewtonSystem::last_was_pcg() const { return impl_->last_was_pcg; }
void NewtonSystem::refactorize_next() { impl_->factor_stale = true; }

bool NewtonSystem::solve(const PowerEvaluation& evaluation, const std::vector<double>& rhs,
                         const std::vector<double>& nu, Accuracy accuracy, std::vector<double>& d,
                         std::stop_token stop) {
  Impl& s = *impl_;
  const int n = static_cast<int>(evaluation.areas.size());
  const SerialCholmod serial_cholmod;
  // A PCG iteration costs two triangular solves and a product; a factorisation at 100k points
  // costs as much as about 25 of them, so PCG gives up well before that.
  constexpr int kMaxPcgIterations = 16;
  const bool wanted = accuracy.max_relative > 0 || accuracy.l2_relative > 0;
  if (wanted && s.frozen_factor && s.factor_valid && !s.factor_stale && s.m == n - 1) {
    Timer timer;
    if (!s.factor_rounded) s.preconditioner.assign(*s.factor);
    s.factor_rounded = true;
    const bool ok = s.pcg(evaluation, rhs, nu, accuracy, kMaxPcgIterations, d, stop);
    s.stats.solve_seconds += timer.seconds();
    if (ok) {
      ++s.stats.pcg_solves;
      s.last_was_pcg = true;
      return true;
    }
  }
  s.last_was_pcg = false;
  if (!s.factorize_current(evaluation)) return false;
  Timer timer;
  s.apply_factor(rhs, d);
  s.stats.solve_seconds += timer.seconds();
  return std::all_of(d.begin(), d.end(), [](double v) { return std::isfinite(v); });
}

}  // namespace otquad::detail
