#include "core/conformal/laplacian_system.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/CholmodSupport>

#include "core/common/errors.h"

namespace otquad::conformal_detail {

struct LaplacianSystem::Solver {
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt;
};

LaplacianSystem::LaplacianSystem(const std::vector<std::array<int, 2>>& edge_vertices, std::vector<int> column)
    : edge_vertices_(edge_vertices), column_(std::move(column)), solver_(std::make_unique<Solver>()) {
  for (int c : column_) num_free_ = std::max(num_free_, c + 1);
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(column_.size() + edge_vertices_.size());
  for (int c : column_)
    if (c >= 0) triplets.emplace_back(c, c, 1.0);
  for (const auto& [a, b] : edge_vertices_) {
    const int ca = column_[a], cb = column_[b];
    if (ca >= 0 && cb >= 0) triplets.emplace_back(std::max(ca, cb), std::min(ca, cb), 1.0);
  }
  matrix_.resize(num_free_, num_free_);
  matrix_.setFromTriplets(triplets.begin(), triplets.end());
  matrix_.makeCompressed();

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

void LaplacianSystem::clear() { std::fill(matrix_.valuePtr(), matrix_.valuePtr() + matrix_.nonZeros(), 0.0); }

double LaplacianSystem::factorize() {
  if (!analysed_) {
    solver_->llt.analyzePattern(matrix_);
    analysed_ = true;
  }
  solver_->llt.setShift(0.0);
  solver_->llt.factorize(matrix_);
  if (solver_->llt.info() == Eigen::Success) return 0.0;
  double max_diag = 0;
  for (long i : diag_)
    if (i >= 0) max_diag = std::max(max_diag, std::abs(matrix_.valuePtr()[i]));
  for (double shift = 1e-12 * std::max(max_diag, 1e-300); shift < 1e-2 * max_diag; shift *= 10) {
    solver_->llt.setShift(shift);
    solver_->llt.factorize(matrix_);
    if (solver_->llt.info() == Eigen::Success) return shift;
  }
  return -1.0;
}

Eigen::VectorXd LaplacianSystem::solve(const Eigen::VectorXd& rhs) const {
  Eigen::VectorXd x = solver_->llt.solve(rhs);
  return x;
}

Eigen::MatrixXd LaplacianSystem::solve(const Eigen::MatrixXd& rhs) const {
  Eigen::MatrixXd x = solver_->llt.solve(rhs);
  return x;
}

Eigen::VectorXd LaplacianSystem::multiply(const Eigen::VectorXd& x) const {
  Eigen::VectorXd y = matrix_.selfadjointView<Eigen::Lower>() * x;
  return y;
}

}  // namespace otquad::conformal_detail
