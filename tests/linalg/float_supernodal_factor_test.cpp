#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <cholmod.h>

#include "core/linalg/cholmod_view.h"
#include "core/linalg/float_supernodal_factor.h"
#include "core/linalg/huge_page_buffer.h"
#include "core/linalg/lent_factor_values.h"

using namespace otquad::linalg;

namespace {

// A random SPD matrix, upper triangle in CSC: a grid graph with random weights plus random long
// edges (so supernodes have rows far below their block), strictly diagonally dominant.
struct RandomSpd {
  int n = 0;
  std::vector<int> outer, inner;
  std::vector<double> values;

  RandomSpd(int nx, int ny, unsigned seed) : n(nx * ny) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> weight(0.5, 2.0), shift(0.001, 0.1);
    std::uniform_int_distribution<int> vertex(0, n - 1);
    std::vector<std::vector<std::pair<int, double>>> upper(n);  // per column j: (i < j, a_ij)
    std::vector<double> diagonal(n);
    auto add = [&](int a, int b) {
      if (a == b) return;
      const double w = weight(rng);
      upper[std::max(a, b)].emplace_back(std::min(a, b), -w);
      diagonal[a] += w;
      diagonal[b] += w;
    };
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        const int v = y * nx + x;
        if (x + 1 < nx) add(v, v + 1);
        if (y + 1 < ny) add(v, v + nx);
        if (x + 1 < nx && y + 1 < ny) add(v, v + nx + 1);
      }
    for (int k = 0; k < n / 50; ++k) add(vertex(rng), vertex(rng));
    outer.assign(n + 1, 0);
    for (int j = 0; j < n; ++j) {
      auto& col = upper[j];
      std::sort(col.begin(), col.end());
      for (std::size_t k = 0; k < col.size(); ++k) {
        if (k > 0 && col[k].first == col[k - 1].first) {  // a repeated random edge: merge
          values.back() += col[k].second;
          continue;
        }
        inner.push_back(col[k].first);
        values.push_back(col[k].second);
      }
      inner.push_back(j);
      values.push_back(diagonal[j] + shift(rng));
      outer[j + 1] = static_cast<int>(inner.size());
    }
  }

  cholmod_sparse view() { return upper_csc_view(n, outer, inner, values); }

  std::vector<double> multiply(const std::vector<double>& x) const {
    std::vector<double> y(n, 0.0);
    for (int j = 0; j < n; ++j)
      for (int k = outer[j]; k < outer[j + 1]; ++k) {
        const int i = inner[k];
        y[i] += values[k] * x[j];
        if (i != j) y[j] += values[k] * x[i];
      }
    return y;
  }
};

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

double max_abs_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

double max_abs(const std::vector<double>& a) {
  double worst = 0;
  for (double v : a) worst = std::max(worst, std::abs(v));
  return worst;
}

// CHOLMOD set up as the OT Newton uses it: supernodal, AMD, relaxed amalgamation (wide supernodes
// with explicit zeros, the case the sweeps must get right).
struct Cholmod {
  cholmod_common common{};
  Cholmod() {
    cholmod_start(&common);
    common.supernodal = CHOLMOD_SUPERNODAL;
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_AMD;
    common.nrelax[0] = 16;
    common.nrelax[1] = 64;
    common.nrelax[2] = 192;
    common.print = 0;
  }
  ~Cholmod() { cholmod_finish(&common); }

  // a's supernodal LL^T factor (the caller frees it).
  cholmod_factor* factorized(RandomSpd& a) {
    cholmod_sparse view = a.view();
    cholmod_factor* factor = cholmod_analyze(&view, &common);
    REQUIRE(factor != nullptr);
    REQUIRE(cholmod_factorize(&view, factor, &common));
    return factor;
  }

  std::vector<double> solve(cholmod_factor* factor, const std::vector<double>& rhs) {
    cholmod_dense b = column_view(rhs.data(), rhs.size());
    cholmod_dense* x = cholmod_solve(CHOLMOD_A, factor, &b, &common);
    REQUIRE(x != nullptr);
    const double* v = static_cast<const double*>(x->x);
    std::vector<double> out(v, v + rhs.size());
    cholmod_free_dense(&x, &common);
    return out;
  }
};

std::vector<double> random_vector(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  std::vector<double> v(n);
  for (double& x : v) x = value(rng);
  return v;
}

// PCG iterations to |A x - b| <= rtol |b| from x = 0, or -1 when not within 50.
int pcg_iterations(const RandomSpd& a, FloatSupernodalFactor& m, const std::vector<double>& b, double rtol) {
  const int n = a.n;
  std::vector<double> x(n, 0.0), r = b, z(n), p;
  const double target = rtol * std::sqrt(dot(b, b));
  m.apply(r.data(), z.data());
  p = z;
  double rz = dot(r, z);
  for (int k = 1; k <= 50; ++k) {
    const std::vector<double> q = a.multiply(p);
    const double alpha = rz / dot(p, q);
    for (int i = 0; i < n; ++i) x[i] += alpha * p[i], r[i] -= alpha * q[i];
    if (std::sqrt(dot(r, r)) <= target) return k;
    m.apply(r.data(), z.data());
    const double rz_next = dot(r, z);
    for (int i = 0; i < n; ++i) p[i] = z[i] + rz_next / rz * p[i];
    rz = rz_next;
  }
  return -1;
}

}  // namespace

TEST_CASE("FloatSupernodalFactor: both sweep kernels solve with the rounded factor as CHOLMOD does") {
  RandomSpd a(70, 60, 7);
  Cholmod cholmod;
  cholmod_factor* factor = cholmod.factorized(a);
  REQUIRE(factor->minor == factor->n);
  REQUIRE(factor->is_super);
  int multi_column = 0;  // the sweeps' block and below-block paths are both exercised
  for (std::size_t s = 0; s < factor->nsuper; ++s)
    multi_column += static_cast<const int*>(factor->super)[s + 1] - static_cast<const int*>(factor->super)[s] > 1;
  CHECK(multi_column > 10);

  const std::vector<double> b = random_vector(a.n, 3);
  const std::vector<double> exact = cholmod.solve(factor, b);
  cholmod_factor* rounded_double = cholmod_copy_factor(factor, &cholmod.common);
  REQUIRE(rounded_double != nullptr);

  FloatSupernodalFactor m;
  m.assign(*factor);
  REQUIRE(m.size() == a.n);
  // The same rounded values as doubles in CHOLMOD's copy: its solve is the reference for the
  // sweeps, which must agree to double accuracy (an indexing error would be far off).
  const float* floats = static_cast<const float*>(factor->x);
  double* doubles = static_cast<double*>(rounded_double->x);
  for (std::size_t k = 0; k < factor->xsize; ++k) doubles[k] = floats[k];
  const std::vector<double> reference = cholmod.solve(rounded_double, b);

  std::vector<double> baseline(a.n), avx2(a.n);
  m.set_kernel(SweepKernel::baseline);
  m.apply(b.data(), baseline.data());
  CHECK(max_abs_difference(baseline, reference) <= 1e-11 * max_abs(reference));
  // Rounding L to float moves the solution by about the condition number times float epsilon.
  CHECK(max_abs_difference(baseline, exact) <= 1e-5 * max_abs(exact));
  CHECK(max_abs_difference(baseline, exact) > 0);
  if (avx2_sweeps_available()) {
    m.set_kernel(SweepKernel::avx2);
    m.apply(b.data(), avx2.data());
    CHECK(avx2 == baseline);  // same operations in the same order: the same rounding
  } else {
    MESSAGE("no AVX2 on this CPU: only the baseline sweeps tested");
  }
  cholmod_free_factor(&rounded_double, &cholmod.common);
  cholmod_free_factor(&factor, &cholmod.common);
}

TEST_CASE("FloatSupernodalFactor: the rounded factor preconditions its own matrix in at most 2 PCG iterations") {
  RandomSpd a(120, 100, 11);
  Cholmod cholmod;
  cholmod_factor* factor = cholmod.factorized(a);
  FloatSupernodalFactor m;
  m.assign(*factor);
  const std::vector<double> b = random_vector(a.n, 5);
  for (SweepKernel kernel : {SweepKernel::baseline, SweepKernel::avx2}) {
    m.set_kernel(kernel);
    const int iterations = pcg_iterations(a, m, b, 1e-10);
    CHECK(iterations >= 1);
    CHECK(iterations <= 2);
  }
  cholmod_free_factor(&factor, &cholmod.common);
}

TEST_CASE("lend_factor_values: CHOLMOD factorises into the buffer, and again in place, with the same factor") {
  RandomSpd a(40, 30, 13);
  Cholmod cholmod;
  cholmod_sparse view = a.view();
  cholmod_factor* own = cholmod_analyze(&view, &cholmod.common);
  cholmod_factor* lent = cholmod_analyze(&view, &cholmod.common);
  REQUIRE(own != nullptr);
  REQUIRE(lent != nullptr);
  HugePageBuffer buffer;
  REQUIRE(lend_factor_values(*lent, buffer));
  CHECK(lent->x == buffer.data());
  CHECK(buffer.size() >= lent->xsize + lent->xsize / 10);
  CHECK_FALSE(lend_factor_values(*lent, buffer));  // already numeric
  REQUIRE(cholmod_factorize(&view, own, &cholmod.common));
  REQUIRE(cholmod_factorize(&view, lent, &cholmod.common));
  CHECK(lent->x == buffer.data());
  const std::vector<double> b = random_vector(a.n, 17);
  CHECK(cholmod.solve(lent, b) == cholmod.solve(own, b));

  // Rounded in place, then refactorised: the buffer holds a double factor again.
  FloatSupernodalFactor m;
  m.assign(*lent);
  for (double& v : a.values) v *= 2.0;
  REQUIRE(cholmod_factorize(&view, lent, &cholmod.common));
  REQUIRE(cholmod_factorize(&view, own, &cholmod.common));
  CHECK(lent->x == buffer.data());
  CHECK(cholmod.solve(lent, b) == cholmod.solve(own, b));

  // A smaller factor fits the same buffer.
  const double* before = buffer.data();
  CHECK(buffer.reserve(lent->xsize / 2, lent->xsize));
  CHECK(buffer.data() == before);
  reclaim_factor_values(*lent, buffer);
  CHECK(lent->x == nullptr);
  cholmod_free_factor(&lent, &cholmod.common);
  cholmod_free_factor(&own, &cholmod.common);
}
