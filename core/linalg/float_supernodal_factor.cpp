#include "core/linalg/float_supernodal_factor.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <functional>
#include <queue>

#include <tbb/parallel_invoke.h>

#include <cholmod.h>

namespace otquad::linalg {
namespace {

// sum_{i in [begin, end)} col[i] t[i], in eight interleaved sums: one running sum is a chain of
// dependent additions (4 cycles each) that the compiler may not reorder. The backward sweep took
// 2.5x the forward sweep's time with one sum, 1.9x with four, 1.3x with eight and the prefetch
// below (a synthetic 12M-value factor).
[[gnu::always_inline]] inline double dot_below(const float* col, const double* t, int begin, int end) {
  double sums[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  int i = begin;
  for (; i + 8 <= end; i += 8)
    for (int l = 0; l < 8; ++l) sums[l] += static_cast<double>(col[i + l]) * t[i + l];
  double rest = 0;
  for (; i < end; ++i) rest += static_cast<double>(col[i]) * t[i];
  return (((sums[0] + sums[4]) + (sums[1] + sums[5])) + ((sums[2] + sums[6]) + (sums[3] + sums[7]))) + rest;
}

// Per supernode, the dense triangular solve on its diagonal block and the update of the rows
// below, gathered in `t` and scattered once. Inlined into one function per kernel, so each is
// compiled for its instruction set (AVX2: the float -> double conversions and products run 4
// wide instead of SSE2's 2).
[[gnu::always_inline]] inline void forward_sweep_body(const FloatSupernode* nodes, int count, double* work,
                                                      double* t) {
  for (int s = 0; s < count; ++s) {
    const FloatSupernode& sn = nodes[s];
    for (int i = 0; i < sn.columns; ++i) t[i] = work[sn.first_column + i];
    for (int i = sn.columns; i < sn.rows; ++i) t[i] = 0.0;
    for (int j = 0; j < sn.columns; ++j) {
      const float* col = sn.x + static_cast<std::size_t>(j) * sn.rows;
      const double yj = t[j] / col[j];
      t[j] = yj;
      for (int i = j + 1; i < sn.rows; ++i) t[i] -= static_cast<double>(col[i]) * yj;
    }
    for (int i = 0; i < sn.columns; ++i) work[sn.first_column + i] = t[i];
    for (int i = sn.columns; i < sn.rows; ++i) work[sn.row[i]] += t[i];
  }
}

// forward_sweep_body for a range of supernodes whose updates of rows >= `top_column` (columns of
// supernodes after the range, which another thread's range may update concurrently) are appended
// to `log` instead, in order, for replay_top_updates to add afterwards.
[[gnu::always_inline]] inline void forward_sweep_logged_body(const FloatSupernode* nodes, int count, double* work,
                                                             double* t, int top_column, double* log) {
  for (int s = 0; s < count; ++s) {
    const FloatSupernode& sn = nodes[s];
    for (int i = 0; i < sn.columns; ++i) t[i] = work[sn.first_column + i];
    for (int i = sn.columns; i < sn.rows; ++i) t[i] = 0.0;
    for (int j = 0; j < sn.columns; ++j) {
      const float* col = sn.x + static_cast<std::size_t>(j) * sn.rows;
      const double yj = t[j] / col[j];
      t[j] = yj;
      for (int i = j + 1; i < sn.rows; ++i) t[i] -= static_cast<double>(col[i]) * yj;
    }
    for (int i = 0; i < sn.columns; ++i) work[sn.first_column + i] = t[i];
    for (int i = sn.columns; i < sn.rows; ++i)
      if (sn.row[i] >= top_column) *log++ = t[i];
      else work[sn.row[i]] += t[i];
  }
}

// Supernodes in reverse. Per supernode, first the dots of its columns with the rows below the
// diagonal block (independent: in memory order), then the triangular solve on the block. The
// hardware prefetcher follows a descending walk over the supernodes poorly: the next one's
// values are prefetched by hand (backward sweep 21-26 -> 14-16 ms, forward 9-14 ms, on a
// synthetic 12M-value factor).
[[gnu::always_inline]] inline void backward_sweep_body(const FloatSupernode* nodes, int count, double* work,
                                                       double* t, double* below) {
  for (int s = count - 1; s >= 0; --s) {
    const FloatSupernode& sn = nodes[s];
    if (s > 0) {
      const FloatSupernode& next = nodes[s - 1];
      const char* bytes = reinterpret_cast<const char*>(next.x);
      const std::size_t size = static_cast<std::size_t>(next.rows) * next.columns * sizeof(float);
      for (std::size_t b = 0; b < size; b += 64) __builtin_prefetch(bytes + b);
    }
    for (int i = sn.columns; i < sn.rows; ++i) t[i] = work[sn.row[i]];
    for (int j = 0; j < sn.columns; ++j)
      below[j] = dot_below(sn.x + static_cast<std::size_t>(j) * sn.rows, t, sn.columns, sn.rows);
    for (int j = sn.columns - 1; j >= 0; --j) {
      const float* col = sn.x + static_cast<std::size_t>(j) * sn.rows;
      t[j] = (work[sn.first_column + j] - below[j] - dot_below(col, t, j + 1, sn.columns)) / col[j];
    }
    for (int i = 0; i < sn.columns; ++i) work[sn.first_column + i] = t[i];
  }
}

[[gnu::target("avx2")]] void forward_sweep_avx2(const FloatSupernode* nodes, int count, double* work, double* t) {
  forward_sweep_body(nodes, count, work, t);
}
void forward_sweep_baseline(const FloatSupernode* nodes, int count, double* work, double* t) {
  forward_sweep_body(nodes, count, work, t);
}
[[gnu::target("avx2")]] void forward_sweep_logged_avx2(const FloatSupernode* nodes, int count, double* work,
                                                      double* t, int top_column, double* log) {
  forward_sweep_logged_body(nodes, count, work, t, top_column, log);
}
void forward_sweep_logged_baseline(const FloatSupernode* nodes, int count, double* work, double* t, int top_column,
                                   double* log) {
  forward_sweep_logged_body(nodes, count, work, t, top_column, log);
}
[[gnu::target("avx2")]] void backward_sweep_avx2(const FloatSupernode* nodes, int count, double* work, double* t,
                                                 double* below) {
  backward_sweep_body(nodes, count, work, t, below);
}
void backward_sweep_baseline(const FloatSupernode* nodes, int count, double* work, double* t, double* below) {
  backward_sweep_body(nodes, count, work, t, below);
}

// An AVX2 request on a CPU without it runs the baseline rather than fault.
bool use_avx2(SweepKernel kernel) { return kernel != SweepKernel::baseline && avx2_sweeps_available(); }

void forward_sweep_logged(SweepKernel kernel, const FloatSupernode* nodes, int count, double* work, double* t,
                          int top_column, double* log) {
  if (use_avx2(kernel)) forward_sweep_logged_avx2(nodes, count, work, t, top_column, log);
  else forward_sweep_logged_baseline(nodes, count, work, t, top_column, log);
}

// Adds the updates forward_sweep_logged appended for nodes[0, count), in the same order.
void replay_top_updates(const FloatSupernode* nodes, int count, int top_column, const double* log, double* work) {
  for (int s = 0; s < count; ++s) {
    const FloatSupernode& sn = nodes[s];
    for (int i = sn.columns; i < sn.rows; ++i)
      if (sn.row[i] >= top_column) work[sn.row[i]] += *log++;
  }
}

}  // namespace

TwoWaySplit split_supernodes(const FloatSupernode* nodes, int count) {
  TwoWaySplit split{count, count};
  if (count < 2) return split;
  const int n = nodes[count - 1].first_column + nodes[count - 1].columns;
  std::vector<int> owner(n);
  for (int s = 0; s < count; ++s)
    for (int j = 0; j < nodes[s].columns; ++j) owner[nodes[s].first_column + j] = s;
  // The values read per supernode are the sweeps' cost (memory bound).
  std::vector<double> prefix(count + 1, 0.0);
  for (int s = 0; s < count; ++s)
    prefix[s + 1] = prefix[s] + static_cast<double>(nodes[s].rows) * nodes[s].columns;
  // Supernodes come in postorder (children before parents): for A = [0, k) the earliest parent
  // outside A is where the top part must begin, since A's updates may not reach B's columns.
  std::priority_queue<int, std::vector<int>, std::greater<>> parents;
  double best = prefix[count];
  for (int k = 1; k < count; ++k) {
    const FloatSupernode& last = nodes[k - 1];
    if (last.rows > last.columns) parents.push(owner[last.row[last.columns]]);
    while (!parents.empty() && parents.top() < k) parents.pop();
    const int top = parents.empty() ? count : parents.top();
    const double cost = std::max(prefix[k], prefix[top] - prefix[k]) + (prefix[count] - prefix[top]);
    if (cost < best) best = cost, split = {k, top};
  }
  return split;
}

bool avx2_sweeps_available() { return __builtin_cpu_supports("avx2"); }

void forward_sweep(SweepKernel kernel, const FloatSupernode* nodes, int count, double* work, double* t) {
  if (use_avx2(kernel)) forward_sweep_avx2(nodes, count, work, t);
  else forward_sweep_baseline(nodes, count, work, t);
}

void backward_sweep(SweepKernel kernel, const FloatSupernode* nodes, int count, double* work, double* t,
                    double* below) {
  if (use_avx2(kernel)) backward_sweep_avx2(nodes, count, work, t, below);
  else backward_sweep_baseline(nodes, count, work, t, below);
}

void FloatSupernodalFactor::assign(cholmod_factor& factor) {
  // Each float is written below the double it comes from, so a forward pass never overwrites a
  // double not yet read; memcpy keeps the compiler from reordering the overlapping accesses.
  unsigned char* bytes = static_cast<unsigned char*>(factor.x);
  for (std::size_t k = 0; k < factor.xsize; ++k) {
    double value;
    std::memcpy(&value, bytes + k * sizeof(double), sizeof value);
    const float rounded = static_cast<float>(value);
    std::memcpy(bytes + k * sizeof(float), &rounded, sizeof rounded);
  }
  const float* v = static_cast<const float*>(factor.x);
  perm_ = static_cast<const int*>(factor.Perm);
  const int* super = static_cast<const int*>(factor.super);
  const int* pi = static_cast<const int*>(factor.pi);
  const int* px = static_cast<const int*>(factor.px);
  const int* rows = static_cast<const int*>(factor.s);
  nodes_.resize(factor.nsuper);
  int widest = 1;
  for (std::size_t s = 0; s < factor.nsuper; ++s) {
    nodes_[s] = {super[s], super[s + 1] - super[s], pi[s + 1] - pi[s], rows + pi[s], v + px[s]};
    widest = std::max(widest, nodes_[s].rows);
  }
  work_.resize(factor.n);
  local_.resize(widest);
  below_.resize(widest);
  split_ = {0, 0};
  seconds_[0] = seconds_[1] = 0;
  applications_ = 0;
  if (threads_ == Threads::one) return;
  const TwoWaySplit split = split_supernodes(nodes_.data(), static_cast<int>(nodes_.size()));
  const int count = static_cast<int>(nodes_.size());
  // Worth a second thread only when both ranges carry real work (a chain-like tree has none).
  std::size_t size_a = 0, size_b = 0, log_size = 0;
  for (int s = 0; s < split.b_begin; ++s) size_a += static_cast<std::size_t>(nodes_[s].rows) * nodes_[s].columns;
  for (int s = split.b_begin; s < split.top_begin; ++s)
    size_b += static_cast<std::size_t>(nodes_[s].rows) * nodes_[s].columns;
  const std::size_t total = factor.xsize;
  if (split.b_begin >= count || std::min(size_a, size_b) < total / 8) return;
  split_ = split;
  top_column_ = split.top_begin < count ? nodes_[split.top_begin].first_column : static_cast<int>(factor.n);
  for (int s = split.b_begin; s < split.top_begin; ++s)
    for (int i = nodes_[s].columns; i < nodes_[s].rows; ++i) log_size += nodes_[s].row[i] >= top_column_;
  log_.resize(log_size);
  local_b_.resize(widest);
  below_b_.resize(widest);
}

void FloatSupernodalFactor::apply(const double* r, double* out) {
  const int n = static_cast<int>(work_.size());
  for (int k = 0; k < n; ++k) work_[k] = r[perm_[k]];
  const int count = static_cast<int>(nodes_.size());
  const bool split = use_split();
  const auto start = std::chrono::steady_clock::now();
  if (split) {
    apply_split();
  } else {
    forward_sweep(kernel_, nodes_.data(), count, work_.data(), local_.data());
    backward_sweep(kernel_, nodes_.data(), count, work_.data(), local_.data(), below_.data());
  }
  if (threads_ == Threads::measured && split_.top_begin > 0)
    seconds_[split] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (int k = 0; k < n; ++k) out[perm_[k]] = work_[k];
}

bool FloatSupernodalFactor::use_split() {
  if (split_.top_begin == 0) return false;
  if (threads_ == Threads::two) return true;
  if (seconds_[0] == 0) return false;
  if (seconds_[1] == 0) return true;
  const bool faster = seconds_[1] < seconds_[0];
  return ++applications_ % kProbeInterval == 0 ? !faster : faster;
}

void FloatSupernodalFactor::apply_split() {
  // A = [0, b), B = [b, top), top = [top, count): neither A nor B updates the other's columns,
  // so they run side by side. Every value is computed by the same operations in the same order as
  // the serial sweeps: B's updates of the top's rows follow A's there (replayed from the log).
  const int count = static_cast<int>(nodes_.size()), b = split_.b_begin, top = split_.top_begin;
  const FloatSupernode* nodes = nodes_.data();
  const int top_column = top_column_;
  double* work = work_.data();
  tbb::parallel_invoke([&] { forward_sweep(kernel_, nodes, b, work, local_.data()); },
                       [&] { forward_sweep_logged(kernel_, nodes + b, top - b, work, local_b_.data(), top_column,
                                                  log_.data()); });
  replay_top_updates(nodes + b, top - b, top_column, log_.data(), work);
  forward_sweep(kernel_, nodes + top, count - top, work, local_.data());
  backward_sweep(kernel_, nodes + top, count - top, work, local_.data(), below_.data());
  tbb::parallel_invoke([&] { backward_sweep(kernel_, nodes, b, work, local_.data(), below_.data()); },
                       [&] { backward_sweep(kernel_, nodes + b, top - b, work, local_b_.data(), below_b_.data()); });
}

}  // namespace otquad::linalg
