#pragma once
// A Newton iteration of the conformal solve, as data for convergence traces.

namespace otquad {

struct NewtonStep {
  int round = 0;              // solve it belongs to (the map re-solves after flat splits)
  double max_error = 0;       // radians, max |target - angle sum| before the step
  double step = 0;            // accepted step length (1 = the full Newton step)
  bool capped = false;        // the log-spread cap shortened the first trial
  int trials = 0;             // line search evaluations of the angle sums
  int pcg_iterations = -1;    // of the solve preconditioned by an older factor (-1: none tried)
  bool refactorized = false;  // a numeric factorization was made for this step
  int flat_faces = 0;         // before the step: an angle above pi - 1e-6 (degenerate ones included)
  int degenerate_faces = 0;   // before the step: the triangle inequality broken
  double seconds = 0;         // wall, the whole iteration
};

}  // namespace otquad
