#pragma once
// Private to core/ot: the linear system of one Newton step of the OT solve, J d = nu - area with
// the last weight fixed (the energy is invariant under adding a constant to all weights), J the
// area Jacobian (a weighted graph Laplacian). Solved by CHOLMOD's supernodal Cholesky, or, when
// an earlier factor exists, by conjugate gradients preconditioned with that (frozen) factor, its
// values rounded to float once its own Newton step is solved: near the solution the Jacobian
// changes little between iterations and a few triangular solves cost far less than a new
// factorisation.
#include <memory>
#include <stop_token>
#include <vector>

#include "core/ot/power_diagram_engine.h"

namespace otquad::detail {

struct NewtonSolveStats {
  int analyses = 0;        // symbolic analyses (pattern changes)
  int factorizations = 0;  // numeric factorisations
  int pcg_solves = 0;      // steps answered by PCG with an older factor
  int pcg_iterations = 0;  // all PCG iterations, including those of PCG attempts that gave up
  double analysis_seconds = 0;
  double factorization_seconds = 0;
  double solve_seconds = 0;  // triangular solves and PCG
};

class NewtonSystem {
 public:
  // `frozen_factor`: try PCG with the last factor before factorising again.
  explicit NewtonSystem(bool frozen_factor);
  ~NewtonSystem();
  NewtonSystem(const NewtonSystem&) = delete;
  NewtonSystem& operator=(const NewtonSystem&) = delete;

  // When a PCG answer d is good enough, with r = J d - rhs: max_i |r_i| / nu_i <= max_relative
  // (the linear model's prediction of the next max relative error, for full steps) and
  // |r|_2 <= l2_relative |rhs|_2 (for damped steps: d stays a descent direction of |rhs|_2).
  // Both <= 0 (the default): no PCG, factorise.
  struct Accuracy {
    double max_relative = 0;
    double l2_relative = 0;
  };
  // Solves J d = rhs with d[n-1] = 0 for the Jacobian of `evaluation`, by PCG when an earlier
  // factor exists and PCG meets `accuracy` quickly, else by a factorisation (exact). Returns false
  // when the factorisation fails (the matrix is not positive definite).
  bool solve(const PowerEvaluation& evaluation, const std::vector<double>& rhs, const std::vector<double>& nu,
             Accuracy accuracy, std::vector<double>& d, std::stop_token stop = {});

  // Whether the last solve's answer came from PCG (an inexact direction).
  bool last_was_pcg() const;
  // The next solve factorises: the caller saw the last PCG direction make too little progress.
  void refactorize_next();

  const NewtonSolveStats& stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace otquad::detail
