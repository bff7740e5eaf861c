#include "core/linalg/float_supernodal_factor.h"

#include <algorithm>
#include <cstring>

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
[[gnu::target("avx2")]] void backward_sweep_avx2(const FloatSupernode* nodes, int count, double* work, double* t,
                                                 double* below) {
  backward_sweep_body(nodes, count, work, t, below);
}
void backward_sweep_baseline(const FloatSupernode* nodes, int count, double* work, double* t, double* below) {
  backward_sweep_body(nodes, count, work, t, below);
}

// An AVX2 request on a CPU without it runs the baseline rather than fault.
bool use_avx2(SweepKernel kernel) { return kernel != SweepKernel::baseline && avx2_sweeps_available(); }

}  // namespace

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
}

void FloatSupernodalFactor::apply(const double* r, double* out) {
  const int n = static_cast<int>(work_.size());
  for (int k = 0; k < n; ++k) work_[k] = r[perm_[k]];
  const int count = static_cast<int>(nodes_.size());
  forward_sweep(kernel_, nodes_.data(), count, work_.data(), local_.data());
  backward_sweep(kernel_, nodes_.data(), count, work_.data(), local_.data(), below_.data());
  for (int k = 0; k < n; ++k) out[perm_[k]] = work_[k];
}

}  // namespace otquad::linalg
