#pragma once
// A Laplacian-shaped symmetric system over the free vertices of a mesh: a fixed sparsity pattern
// (lower triangle, one entry per free vertex and per edge between free vertices) whose values are
// refilled in place, factorized by CHOLMOD supernodal LLT with the symbolic analysis done once.
#include <array>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace otquad::conformal_detail {

class LaplacianSystem {
 public:
  // `column[v]` is the unknown index of vertex v, or -1 when v is eliminated (fixed). `ordering`:
  // a fill-reducing permutation of the columns (new to old, as CHOLMOD's Perm), or empty to have one
  // computed at the first factorize().
  LaplacianSystem(const std::vector<std::array<int, 2>>& edge_vertices, std::vector<int> column,
                  std::vector<int> ordering = {});
  ~LaplacianSystem();
  LaplacianSystem(const LaplacianSystem&) = delete;
  LaplacianSystem& operator=(const LaplacianSystem&) = delete;

  int size() const { return num_free_; }
  const std::vector<int>& column() const { return column_; }

  // Zeroes the values, then adds weight w of edge e: +w to both free diagonals, -w off-diagonal.
  void clear();
  void add_edge(int e, double w) {
    const auto [a, b] = edge_vertices_[e];
    double* x = matrix_.valuePtr();
    if (diag_[a] >= 0) x[diag_[a]] += w;
    if (diag_[b] >= 0) x[diag_[b]] += w;
    if (offdiag_[e] >= 0) x[offdiag_[e]] -= w;
  }
  void add_diagonal(int v, double value) {
    if (diag_[v] >= 0) matrix_.valuePtr()[diag_[v]] += value;
  }
  // Overwrite one entry (vertex v's diagonal; edge e's off-diagonal with -w): calls for distinct v
  // or e touch distinct values, so they may run in parallel. Setting every diagonal and edge
  // replaces clear() and add_edge().
  void set_diagonal(int v, double value) {
    if (diag_[v] >= 0) matrix_.valuePtr()[diag_[v]] = value;
  }
  void set_edge(int e, double w) {
    if (offdiag_[e] >= 0) matrix_.valuePtr()[offdiag_[e]] = -w;
  }

  // Takes a fill-reducing ordering (as the constructor's) while no analysis has been made, so a
  // system can be built before the ordering it will share is known.
  void use_ordering(std::vector<int> ordering) {
    if (!analysed_) ordering_ = std::move(ordering);
  }
  // The symbolic analysis now (otherwise the first factorize() does it): then ordering() is known
  // before any values are.
  void analyse_pattern() {
    if (!analysed_) analyse();
  }
  // Numeric factorization (analysis on the first call). On failure to be positive definite, retries
  // with a growing diagonal shift; returns the shift used (0 normally), or a negative value if
  // even a large shift failed.
  double factorize();
  // Solves with the last factorization (exact, in double); rhs and result indexed by column. Throws
  // SolverError once a solve_preconditioned() iteration has rounded that factorization to float.
  Eigen::VectorXd solve(const Eigen::VectorXd& rhs) const;
  Eigen::MatrixXd solve(const Eigen::MatrixXd& rhs) const;

  // Conjugate gradients on the current values, preconditioned by the last factorization (of earlier
  // values: Newton's Hessian changes slowly, so a stale factor is an excellent preconditioner and
  // saves a numeric factorization). The factor is rounded to float in place for the iterations
  // (half the bytes per application; the start x = M^-1 rhs is still the exact double solve while it
  // is not rounded). Hand-written: Eigen's CG wants its own preconditioner types.
  // Returns false when |A x - rhs| <= rtol |rhs| was not reached in max_iterations (or on breakdown).
  bool solve_preconditioned(const Eigen::VectorXd& rhs, Eigen::VectorXd& x, double rtol, int max_iterations,
                            int* iterations = nullptr);
  bool has_factorization() const { return factorized_ || borrowed_ != nullptr; }
  // Takes over `old`'s factor memory for this system's factorizations, before this system's
  // analysis (otherwise a no-op): a fresh block costs a page fault per page at the first
  // factorization. `old` keeps its values and ordering but loses its analysis and factorization.
  // For the system of a refined mesh, whose factor is slightly larger.
  void take_factor_memory(LaplacianSystem& old);
  // Marks the factorization as unusable (of another problem) while keeping the symbolic analysis
  // and the factor's memory for the next factorize(); a borrowed one is released.
  void forget_factorization();

  // Preconditions this system, a refinement of `coarse`'s mesh (coarse's columns first and
  // unchanged, the added vertices' columns after), with `coarse`'s factorization instead of a new
  // one: the rows the refinement changed (the added vertices and their neighbours) are corrected
  // exactly, a Woodbury correction on the neighbours and a Schur complement for the added columns,
  // so PCG sees the refined Hessian with the coarse factor's staleness only. The correction is
  // built from both systems' values at the first solve_preconditioned(), which returns false (the
  // caller then factorizes) when it is too large (over 32 changed rows plus added columns) or
  // fails. Returns false, leaving `coarse` untouched, when coarse has no factorization of its own
  // or its columns are not a prefix of this system's; otherwise takes it, until the next
  // factorize() or forget_factorization() releases it.
  bool borrow_factorization(std::unique_ptr<LaplacianSystem>& coarse);

  // The fill-reducing permutation of the analysis (empty before the first factorize()). A system
  // of the same mesh with vertices appended may take it extended by the new columns in order:
  // that skips the ordering, the expensive part of the analysis.
  const std::vector<int>& ordering() const { return ordering_; }

  // y = A x for the current values (x by column).
  Eigen::VectorXd multiply(const Eigen::VectorXd& x) const;

 private:
  struct Solver;
  struct Borrowed;
  void analyse();
  // z = M^-1 r with the factorization (own, else borrowed); false if CHOLMOD failed.
  bool precondition(const Eigen::VectorXd& r, Eigen::VectorXd& z);

  std::vector<std::array<int, 2>> edge_vertices_;
  std::vector<int> column_;
  std::vector<int> ordering_;
  int num_free_ = 0;
  Eigen::SparseMatrix<double> matrix_;  // lower triangle, column-major
  std::vector<long> diag_;              // per vertex: value index of its diagonal, -1 if fixed
  std::vector<long> offdiag_;           // per edge: value index, -1 if an endpoint is fixed
  std::unique_ptr<Solver> solver_;
  std::unique_ptr<Borrowed> borrowed_;
  bool analysed_ = false;
  bool factorized_ = false;
};

}  // namespace otquad::conformal_detail
