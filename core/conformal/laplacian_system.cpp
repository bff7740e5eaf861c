#include "core/conformal/laplacian_system.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/CholmodSupport>
#include <Eigen/LU>

#include "core/common/errors.h"
#include "core/linalg/cholmod_view.h"
#include "core/linalg/float_supernodal_factor.h"
#include "core/linalg/huge_page_buffer.h"
#include "core/linalg/lent_factor_values.h"

namespace otquad::conformal_detail {

namespace {

// Share of a factor's size its memory holds in reserve: the factor of a mesh refined by a few flat
// splits is slightly larger (take_factor_memory), and the reserve stays virtual until written.
constexpr double kFactorHeadroom = 0.02;

// Eigen's CHOLMOD wrapper allocates a fresh dense result per solve; at 200k unknowns those are
// mmap-sized blocks, so every PCG iteration paid page faults. This exposes the factor so solves can
// go through cholmod_solve2 with workspace kept across calls.
class ReusableLlt : public Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> {
 public:
  cholmod_factor* factor() const { return this->m_cholmodFactor; }
  cholmod_common& common() { return this->cholmod(); }

  // analyzePattern with a fill-reducing permutation of the caller's (CHOLMOD still postorders it).
  void analyze_with_ordering(const Eigen::SparseMatrix<double>& matrix, const std::vector<int>& ordering) {
    if (this->m_cholmodFactor) cholmod_free_factor(&this->m_cholmodFactor, &this->cholmod());
    cholmod_sparse a = Eigen::viewAsCholmod(matrix.selfadjointView<Eigen::Lower>());
    cholmod_common& c = this->cholmod();
    const int nmethods = c.nmethods, method = c.method[0].ordering;
    c.nmethods = 1;
    c.method[0].ordering = CHOLMOD_GIVEN;
    this->m_cholmodFactor = cholmod_analyze_p(&a, const_cast<int*>(ordering.data()), nullptr, 0, &c);
    c.nmethods = nmethods, c.method[0].ordering = method;
    this->m_isInitialized = true;
    this->m_info = this->m_cholmodFactor ? Eigen::Success : Eigen::NumericalIssue;
    this->m_analysisIsOk = this->m_cholmodFactor != nullptr;
    this->m_factorizationIsOk = false;
  }

  // Frees the factor (analysis and values), as before the first analysis.
  void free_factor() {
    if (this->m_cholmodFactor) cholmod_free_factor(&this->m_cholmodFactor, &this->cholmod());
    this->m_analysisIsOk = false;
    this->m_factorizationIsOk = false;
  }
};

}  // namespace

struct LaplacianSystem::Solver {
  ReusableLlt llt;
  // The factor's numeric values, lent to CHOLMOD: a fresh block of CHOLMOD's own costs a page
  // fault per 4 KiB at the first factorisation (118 MB at 221k vertices). A pointer, so a system
  // of the refined mesh can take it over (take_factor_memory).
  std::unique_ptr<linalg::HugePageBuffer> values = std::make_unique<linalg::HugePageBuffer>();
  // PCG's preconditioner: the factor rounded to float in place (see FloatSupernodalFactor), at the
  // first use as a preconditioner after a factorisation; then only refactorising makes exact solves
  // possible again.
  linalg::FloatSupernodalFactor rounded;
  bool is_rounded = false;
  cholmod_dense* x = nullptr;
  cholmod_dense* y = nullptr;
  cholmod_dense* e = nullptr;

  ~Solver() {
    cholmod_free_dense(&x, &llt.common());
    cholmod_free_dense(&y, &llt.common());
    cholmod_free_dense(&e, &llt.common());
    if (llt.factor()) linalg::reclaim_factor_values(*llt.factor(), *values);
  }

  void factorize(const Eigen::SparseMatrix<double>& matrix) {
    linalg::lend_factor_values(*llt.factor(), *values, kFactorHeadroom);
    llt.factorize(matrix);
    is_rounded = false;
  }

  // out = M^-1 rhs with the float-rounded factor, rounding it first if needed.
  void precondition(const Eigen::VectorXd& rhs, Eigen::VectorXd& out) {
    if (!is_rounded) rounded.assign(*llt.factor());
    is_rounded = true;
    out.resize(rhs.size());
    rounded.apply(rhs.data(), out.data());
  }
  Eigen::MatrixXd precondition(const Eigen::MatrixXd& rhs) {
    Eigen::MatrixXd out(rhs.rows(), rhs.cols());
    Eigen::VectorXd column;
    for (Eigen::Index j = 0; j < rhs.cols(); ++j) {
      precondition(rhs.col(j), column);
      out.col(j) = column;
    }
    return out;
  }

  // out = A^-1 rhs with the current (double) factor; false if CHOLMOD failed.
  bool solve_into(const Eigen::VectorXd& rhs, Eigen::VectorXd& out) {
    if (is_rounded) throw SolverError("conformal", "exact solve with a factor already rounded to float");
    cholmod_dense b = linalg::column_view(rhs.data(), static_cast<std::size_t>(rhs.size()));
    if (!cholmod_solve2(CHOLMOD_A, llt.factor(), &b, nullptr, &x, nullptr, &y, &e, &llt.common())) return false;
    out.resize(rhs.size());
    std::copy_n(static_cast<const double*>(x->x), rhs.size(), out.data());
    return true;
  }
};

// The coarse factor F preconditions the refined system through M = [[G, B], [B^T, C]] with
// G = F + U D U^T: U selects the coarse columns next to added ones, D their block's change
// (refined minus coarse values), B and C the refined couplings to and among the added columns.
// G^-1 y = F^-1 y - W K^-1 D U^T F^-1 y (Woodbury: W = F^-1 U, K = I + D U^T W), and M^-1 by
// block elimination of the added columns, so each application costs one solve with F.
struct LaplacianSystem::Borrowed {
  // More changed rows plus added columns than this are refactorized instead: each is a column of
  // the set-up's block solve with F and of the dense num_coarse-row matrices kept (32 columns at
  // 221k vertices: ~57 MB). One flat split changes ~4 rows and adds one column.
  static constexpr int kMaxColumns = 32;

  std::unique_ptr<LaplacianSystem> coarse;
  bool ready = false;
  int num_coarse = 0;
  std::vector<int> changed;             // coarse columns whose rows the refinement changed
  Eigen::MatrixXd w;                    // F^-1 U, num_coarse x changed
  Eigen::MatrixXd d;                    // D, changed x changed
  Eigen::PartialPivLU<Eigen::MatrixXd> k;
  Eigen::SparseMatrix<double> b;        // num_coarse x added
  Eigen::MatrixXd g_inv_b;              // G^-1 B
  Eigen::PartialPivLU<Eigen::MatrixXd> schur;  // C - B^T G^-1 B

  bool solve_g(const Eigen::VectorXd& y, Eigen::VectorXd& out) {
    coarse->solver_->precondition(y, out);
    if (changed.empty()) return true;
    Eigen::VectorXd ut(changed.size());
    for (size_t i = 0; i < changed.size(); ++i) ut[i] = out[changed[i]];
    out -= w * k.solve(d * ut);
    return true;
  }

  // From the refined system's and the coarse one's current values.
  bool set_up(const Eigen::SparseMatrix<double>& refined) {
    const int n = static_cast<int>(refined.rows()), added = n - num_coarse;
    std::vector<int> index(num_coarse, -1);
    std::vector<Eigen::Triplet<double>> b_entries;
    Eigen::MatrixXd c = Eigen::MatrixXd::Zero(added, added);
    for (int j = 0; j < n; ++j)
      for (Eigen::SparseMatrix<double>::InnerIterator it(refined, j); it; ++it) {
        const int i = static_cast<int>(it.row());  // i >= j (lower triangle)
        if (j >= num_coarse) {
          c(i - num_coarse, j - num_coarse) = c(j - num_coarse, i - num_coarse) = it.value();
        } else if (i >= num_coarse) {
          b_entries.emplace_back(j, i - num_coarse, it.value());
          if (index[j] < 0) index[j] = static_cast<int>(changed.size()), changed.push_back(j);
        }
      }
    if (static_cast<int>(changed.size()) + added > kMaxColumns) return false;
    b.resize(num_coarse, added);
    b.setFromTriplets(b_entries.begin(), b_entries.end());
    const int s = static_cast<int>(changed.size());
    d = Eigen::MatrixXd::Zero(s, s);
    auto add_block = [&](const Eigen::SparseMatrix<double>& m, double sign) {
      for (int j : changed)
        for (Eigen::SparseMatrix<double>::InnerIterator it(m, j); it; ++it) {
          const int i = static_cast<int>(it.row());
          if (i >= num_coarse || index[i] < 0) continue;
          d(index[i], index[j]) += sign * it.value();
          if (i != j) d(index[j], index[i]) += sign * it.value();
        }
    };
    add_block(refined, 1.0);
    add_block(coarse->matrix_, -1.0);
    // W and G^-1 B with the coarse factor as rounded to float: the preconditioner is then exactly
    // the Woodbury-corrected rounded factor, a fixed SPD operator for PCG.
    Eigen::MatrixXd u = Eigen::MatrixXd::Zero(num_coarse, s);
    for (int q = 0; q < s; ++q) u(changed[q], q) = 1.0;
    w = coarse->solver_->precondition(u);
    Eigen::MatrixXd uw(s, s);
    for (int q = 0; q < s; ++q) uw.row(q) = w.row(changed[q]);
    k.compute(Eigen::MatrixXd::Identity(s, s) + d * uw);
    g_inv_b = coarse->solver_->precondition(Eigen::MatrixXd(b));
    Eigen::MatrixXd ut(s, added);
    for (int q = 0; q < s; ++q) ut.row(q) = g_inv_b.row(changed[q]);
    g_inv_b -= w * k.solve(d * ut);
    if (!w.allFinite() || !g_inv_b.allFinite()) return false;
    schur.compute(c - Eigen::MatrixXd(b.transpose() * g_inv_b));
    return ready = true;
  }

  bool apply(const Eigen::VectorXd& r, Eigen::VectorXd& z) {
    Eigen::VectorXd y;
    if (!solve_g(r.head(num_coarse), y)) return false;
    const Eigen::VectorXd x_added = schur.solve(r.tail(r.size() - num_coarse) - b.transpose() * y);
    z.resize(r.size());
    z.head(num_coarse) = y - g_inv_b * x_added;
    z.tail(r.size() - num_coarse) = x_added;
    return z.allFinite();
  }
};

LaplacianSystem::LaplacianSystem(const std::vector<std::array<int, 2>>& edge_vertices, std::vector<int> column,
                                 std::vector<int> ordering)
    : edge_vertices_(edge_vertices), column_(std::move(column)), ordering_(std::move(ordering)),
      solver_(std::make_unique<Solver>()) {
  for (int c : column_) num_free_ = std::max(num_free_, c + 1);
  // The compressed lower triangle built directly (rows sorted per column, as setFromTriplets
  // leaves them): the triplets' copy and transposition cost ~2x more at 221k vertices, on the
  // critical path before the minimum degree ordering.
  std::vector<int> outer(num_free_ + 1, 0);
  for (int c : column_)
    if (c >= 0) ++outer[c + 1];
  for (const auto& [a, b] : edge_vertices_) {
    const int ca = column_[a], cb = column_[b];
    if (ca >= 0 && cb >= 0) ++outer[std::min(ca, cb) + 1];
  }
  for (int c = 0; c < num_free_; ++c) outer[c + 1] += outer[c];
  matrix_.resize(num_free_, num_free_);
  matrix_.resizeNonZeros(outer[num_free_]);
  int* inner = matrix_.innerIndexPtr();
  {
    std::vector<int> fill(outer.begin(), outer.end() - 1);
    for (int c : column_)
      if (c >= 0) inner[fill[c]++] = c;
    for (const auto& [a, b] : edge_vertices_) {
      const int ca = column_[a], cb = column_[b];
      if (ca >= 0 && cb >= 0) inner[fill[std::min(ca, cb)]++] = std::max(ca, cb);
    }
  }
  for (int c = 0; c < num_free_; ++c) std::sort(inner + outer[c], inner + outer[c + 1]);
  std::copy(outer.begin(), outer.end(), matrix_.outerIndexPtr());
  std::fill(matrix_.valuePtr(), matrix_.valuePtr() + outer[num_free_], 1.0);

  // Value positions, found once so each refill is a plain scatter.
  auto index_of = [&](int row, int col) -> long {
    const int* inner = matrix_.innerIndexPtr();
    const int* begin = inner + matrix_.outerIndexPtr()[col];
    const int* end = inner + matrix_.outerIndexPtr()[col + 1];
    const int* it = std::lower_bound(begin, end, row);
    return it - inner;
  };
  diag_.assign(column_.size(), -1);
  for (size_t v = 0; v < column_.size(); ++v)
    if (column_[v] >= 0) diag_[v] = index_of(column_[v], column_[v]);
  offdiag_.assign(edge_vertices_.size(), -1);
  for (size_t e = 0; e < edge_vertices_.size(); ++e) {
    const int ca = column_[edge_vertices_[e][0]], cb = column_[edge_vertices_[e][1]];
    if (ca >= 0 && cb >= 0) offdiag_[e] = index_of(std::max(ca, cb), std::min(ca, cb));
  }
  solver_->llt.cholmod().print = 0;  // a not-positive-definite attempt is handled by the caller
}

LaplacianSystem::~LaplacianSystem() = default;

void LaplacianSystem::analyse() {
  if (static_cast<int>(ordering_.size()) == num_free_) {
    solver_->llt.analyze_with_ordering(matrix_, ordering_);
  } else {
    // CHOLMOD's default (AMD here). METIS's factor of these surface Laplacians has ~30 % fewer
    // entries and a third of the flops, but on aphrodite_sub_221k its ordering cost ~1 s more CPU
    // than AMD's for the same numeric factorization time (assembly, not flops, dominates there).
    solver_->llt.analyzePattern(matrix_);
  }
  if (solver_->llt.info() != Eigen::Success) throw SolverError("conformal", "CHOLMOD analysis failed");
  const cholmod_factor* factor = solver_->llt.factor();
  const int* perm = static_cast<const int*>(factor->Perm);
  ordering_.assign(perm, perm + num_free_);
  analysed_ = true;
}

void LaplacianSystem::clear() { std::fill(matrix_.valuePtr(), matrix_.valuePtr() + matrix_.nonZeros(), 0.0); }

bool LaplacianSystem::borrow_factorization(std::unique_ptr<LaplacianSystem>& coarse) {
  if (!coarse || !coarse->factorized_ || coarse->num_free_ >= num_free_) return false;
  for (size_t v = 0; v < coarse->column_.size(); ++v)
    if (coarse->column_[v] != column_[v]) return false;
  borrowed_ = std::make_unique<Borrowed>();
  borrowed_->num_coarse = coarse->num_free_;
  borrowed_->coarse = std::move(coarse);
  return true;
}

void LaplacianSystem::take_factor_memory(LaplacianSystem& old) {
  if (analysed_ || &old == this) return;
  if (cholmod_factor* factor = old.solver_->llt.factor()) linalg::reclaim_factor_values(*factor, *old.solver_->values);
  old.solver_->llt.free_factor();
  old.solver_->is_rounded = false;
  old.analysed_ = false;
  old.factorized_ = false;
  old.borrowed_.reset();
  std::swap(solver_->values, old.solver_->values);
}

void LaplacianSystem::forget_factorization() {
  factorized_ = false;
  borrowed_.reset();
}

bool LaplacianSystem::precondition(const Eigen::VectorXd& r, Eigen::VectorXd& z) {
  if (factorized_) {
    solver_->precondition(r, z);
    return z.allFinite();
  }
  if (!borrowed_) return false;
  if (!borrowed_->ready && !borrowed_->set_up(matrix_)) {
    borrowed_.reset();
    return false;
  }
  return borrowed_->apply(r, z);
}

double LaplacianSystem::factorize() {
  borrowed_.reset();  // its memory before the new factor's
  if (!analysed_) analyse();
  solver_->llt.setShift(0.0);
  solver_->factorize(matrix_);
  factorized_ = solver_->llt.info() == Eigen::Success;
  if (factorized_) return 0.0;
  double max_diag = 0;
  for (long i : diag_)
    if (i >= 0) max_diag = std::max(max_diag, std::abs(matrix_.valuePtr()[i]));
  for (double shift = 1e-12 * std::max(max_diag, 1e-300); shift < 1e-2 * max_diag; shift *= 10) {
    solver_->llt.setShift(shift);
    solver_->factorize(matrix_);
    if (solver_->llt.info() == Eigen::Success) return factorized_ = true, shift;
  }
  return -1.0;
}

Eigen::VectorXd LaplacianSystem::solve(const Eigen::VectorXd& rhs) const {
  Eigen::VectorXd x;
  if (!solver_->solve_into(rhs, x)) throw SolverError("conformal", "CHOLMOD solve failed");
  return x;
}

Eigen::MatrixXd LaplacianSystem::solve(const Eigen::MatrixXd& rhs) const {
  if (solver_->is_rounded) throw SolverError("conformal", "exact solve with a factor already rounded to float");
  Eigen::MatrixXd x = solver_->llt.solve(rhs);
  return x;
}

bool LaplacianSystem::solve_preconditioned(const Eigen::VectorXd& rhs, Eigen::VectorXd& x, double rtol,
                                           int max_iterations, int* iterations) {
  const auto a = matrix_.selfadjointView<Eigen::Lower>();
  const double target = rtol * rhs.norm();
  if (iterations) *iterations = 0;
  // A factor not yet rounded may be of these very values (factorised beforehand, as Newton's
  // first Hessian is): its exact double solve then needs no iteration and no rounding.
  if (factorized_ && !solver_->is_rounded) {
    if (!solver_->solve_into(rhs, x)) return false;
  } else if (!precondition(rhs, x)) {
    return false;
  }
  Eigen::VectorXd r = rhs - a * x;
  if (r.norm() <= target) return true;
  Eigen::VectorXd z(x.size()), ap(x.size());
  if (!precondition(r, z)) return false;
  Eigen::VectorXd p = z;
  double rz = r.dot(z);
  for (int it = 1; it <= max_iterations; ++it) {
    ap.noalias() = a * p;
    const double pap = p.dot(ap);
    if (!(pap > 0) || !(rz > 0)) return false;  // not positive definite along p
    const double alpha = rz / pap;
    x += alpha * p;
    r -= alpha * ap;
    if (iterations) *iterations = it;
    if (r.norm() <= target) return true;
    if (!precondition(r, z)) return false;
    const double rz_next = r.dot(z);
    p = z + (rz_next / rz) * p;
    rz = rz_next;
  }
  return false;
}

Eigen::VectorXd LaplacianSystem::multiply(const Eigen::VectorXd& x) const {
  Eigen::VectorXd y = matrix_.selfadjointView<Eigen::Lower>() * x;
  return y;
}

}  // namespace otquad::conformal_detail
