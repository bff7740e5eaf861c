#pragma once
// A CHOLMOD supernodal LL^T factor with its values rounded to float in place, applied as a
// preconditioner by our own supernodal triangular sweeps (in double).
#include <vector>

struct cholmod_factor_struct;  // cholmod_factor

namespace otquad::linalg {

// One supernode of a CHOLMOD supernodal factor, its values rounded to float.
struct FloatSupernode {
  int first_column, columns, rows;
  const int* row;  // rows[0..columns) are the supernode's own columns
  const float* x;  // rows x columns, column-major
};

// Which compiled version of the sweeps apply() runs: the AVX2 one where the CPU has it, else
// the baseline (x86-64 SSE2) one (also for an AVX2 request on a CPU without it). Both round alike (no FP contraction in ISO C++ mode).
enum class SweepKernel { automatic, baseline, avx2 };
bool avx2_sweeps_available();

// L~ y = work in place, then L~^T x = work in place (`t` and `below` scratch of the widest
// supernode's rows). Exposed for the tests of both kernels.
void forward_sweep(SweepKernel kernel, const FloatSupernode* nodes, int count, double* work, double* t);
void backward_sweep(SweepKernel kernel, const FloatSupernode* nodes, int count, double* work, double* t,
                    double* below);

// The frozen factor as PCG's preconditioner. A PCG iteration is two sweeps over L, bound by
// memory bandwidth, and relaxed supernodes hold many explicit zeros: float halves the bytes read.
// The preconditioner is M = L~ L~^T for the rounded L~, a fixed SPD operator, so PCG's theory
// holds; a caller that needs L itself (an exact solve) must use CHOLMOD's solve before assign().
// The sweeps also skip the two BLAS calls per supernode that CHOLMOD's solve makes. Measured in
// the OT Newton (one solve pair, wall, load ~5): Alex 3.1-3.5 ms -> 1.7-1.8 ms, face103k 17-26 ms
// -> 12-18 ms. In place because a float copy beside the doubles cost 13k page faults (0.17-0.35 s)
// at 103k points.
class FloatSupernodalFactor {
 public:
  // Rounds the values of `factor` (numeric, supernodal LL^T) to float, packed into the front of
  // its own value array: `factor` then no longer holds a usable double factor. Its integer
  // arrays are read in place: `factor` must outlive every apply until the next assign.
  void assign(cholmod_factor_struct& factor);
  // out = P^T L~^-T L~^-1 P r (n entries each; out may not alias r).
  void apply(const double* r, double* out);
  int size() const { return static_cast<int>(work_.size()); }
  void set_kernel(SweepKernel kernel) { kernel_ = kernel; }

 private:
  std::vector<FloatSupernode> nodes_;
  const int* perm_ = nullptr;
  std::vector<double> work_, local_, below_;
  SweepKernel kernel_ = SweepKernel::automatic;
};

}  // namespace otquad::linalg
