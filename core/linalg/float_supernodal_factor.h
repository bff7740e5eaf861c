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

// The sweeps split over two threads: supernodes [0, b_begin) and [b_begin, top_begin) update
// disjoint columns (the supernodes are in postorder, so these are unions of whole subtrees whose
// parents lie outside the other range), then [top_begin, count) runs alone. split_supernodes
// picks the b_begin minimising max(work A, work B) + work top (work: values read); {count, count}
// when there is no split.
struct TwoWaySplit {
  int b_begin = 0, top_begin = 0;
};
TwoWaySplit split_supernodes(const FloatSupernode* nodes, int count);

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
  // From the next assign(): whether each sweep's two independent parts (TwoWaySplit, taken when
  // both are at least 1/8 of the factor) run on two threads (TBB). The result is the same to the
  // last bit either way. `measured` times both ways as apply() runs and takes the faster (on a
  // shared machine the second core may be busy: then the split is slower than serial), trying
  // the other way every kProbeInterval applications. `one` by default: the OT's callers keep
  // their serial sweeps.
  enum class Threads { one, two, measured };
  void set_threads(Threads threads) { threads_ = threads; }
  // The split apply() may use ({0, 0}: none, always serial).
  TwoWaySplit split() const { return split_; }

 private:
  static constexpr int kProbeInterval = 8;
  void apply_split();
  bool use_split();


  std::vector<FloatSupernode> nodes_;
  const int* perm_ = nullptr;
  std::vector<double> work_, local_, below_;
  SweepKernel kernel_ = SweepKernel::automatic;
  Threads threads_ = Threads::one;
  TwoWaySplit split_;
  double seconds_[2] = {0, 0};  // last time of a serial [0] and a split [1] apply (0: none yet)
  int applications_ = 0;
  int top_column_ = 0;  // first column of the top range
  std::vector<double> local_b_, below_b_, log_;  // the second range's scratch, its top updates
};

}  // namespace otquad::linalg
