// O-grid template on the unit disk with equal-area cells.
//
// Construction (a the common cell area, s the square's half side, block 0 the right block; the
// other three are its rotations by 90 degrees, so the template has the square's symmetry):
//  1. Central block: the n x n grid of the square [-s, s]^2 with s = n sqrt(a) / 2, so its cells
//     are exact squares of area a.
//  2. Spokes: straight segments from the square's boundary nodes S_j (j = 0..n on the right edge,
//     j = 0 and n on the diagonals) to circle nodes C_j at angles phi_j. phi_0 = -pi/4, and each
//     next phi_{j+1} is found (bisection) so that the strip S_j C_j C_{j+1} S_{j+1} (polygon area,
//     as the quads are straight-edged) has area m a. The cell area a itself is the root (bisection)
//     of "the last strip ends on the diagonal, phi_n = pi/4": then square + strips tile the
//     inscribed 4n-gon exactly.
//  3. Rings: ring k's node on spoke j is S_j + t_kj (C_j - S_j). Initial t from a trapezoid model
//     of each strip (width growing linearly from the square's spacing to the circle's), then per
//     ring a regularised Gauss-Newton on t_k. so that every column's region between the square and
//     ring k has area k a (cumulative, so errors do not pile up outward). Exact equal areas with
//     straight spokes is a square but near-singular system (its alternating mode t_j = (-1)^j is
//     nearly free), so a small second-difference penalty picks the smooth solution; the areas then
//     match to about 1e-4 relative (measured in the tests).
#include "core/quad/ogrid.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include <Eigen/Cholesky>

#include "core/common/errors.h"

namespace otquad {

namespace {

constexpr double kMaxAreaRatio = 1.05;  // max / min cell area accepted from the equalisation

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

double quad_area(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, const Eigen::Vector2d& d) {
  return 0.5 * (cross2(a, b) + cross2(b, c) + cross2(c, d) + cross2(d, a));
}

Eigen::Vector2d on_circle(double phi) { return {std::cos(phi), std::sin(phi)}; }

struct Spokes {
  double a = 0, s = 0;
  std::vector<Eigen::Vector2d> square, circle;  // j = 0..n, block 0
};

// Circle angles for a given cell area; returns phi_n - pi/4 (increasing in a).
double build_spokes(int n, int m, double a, Spokes& out) {
  out.a = a;
  out.s = 0.5 * n * std::sqrt(a);
  out.square.resize(n + 1);
  out.circle.resize(n + 1);
  for (int j = 0; j <= n; ++j) out.square[j] = {out.s, -out.s + 2.0 * out.s * j / n};
  double phi = -0.25 * std::numbers::pi;
  out.circle[0] = on_circle(phi);
  for (int j = 0; j < n; ++j) {
    double lo = phi, hi = phi + std::numbers::pi;
    for (int it = 0; it < 100; ++it) {
      const double mid = 0.5 * (lo + hi);
      const double area = quad_area(out.square[j], out.circle[j], on_circle(mid), out.square[j + 1]);
      (area < m * a ? lo : hi) = mid;
    }
    phi = 0.5 * (lo + hi);
    out.circle[j + 1] = on_circle(phi);
  }
  return phi - 0.25 * std::numbers::pi;
}

Spokes solve_spokes(int n, int m) {
  Spokes spokes;
  double lo = 0.5 * std::numbers::pi / (n * n + 4.0 * n * m), hi = std::numbers::pi / (n * n + 4.0 * n * m);
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (build_spokes(n, m, mid, spokes) < 0 ? lo : hi) = mid;
  }
  build_spokes(n, m, 0.5 * (lo + hi), spokes);
  return spokes;
}

// Ring parameters t[k][j], k = 0..m, j = 0..n (t[k][n] == t[k][0] by the rotation symmetry).
std::vector<std::vector<double>> solve_rings(int n, int m, const Spokes& sp) {
  auto point = [&](int j, double t) -> Eigen::Vector2d { return sp.square[j] + t * (sp.circle[j] - sp.square[j]); };
  // Trapezoid model per spoke: width ratio q = circle spacing / square spacing around the spoke.
  const double w0 = 2.0 * sp.s / n;
  std::vector<double> q(n + 1);
  for (int j = 0; j <= n; ++j) {
    const int left = j == 0 ? 0 : j - 1, right = j == n ? n - 1 : j;  // strips beside spoke j (mirror at the diagonals)
    q[j] = 0.5 * ((sp.circle[left + 1] - sp.circle[left]).norm() + (sp.circle[right + 1] - sp.circle[right]).norm()) / w0;
  }
  std::vector<std::vector<double>> t(m + 1, std::vector<double>(n + 1, 0.0));
  for (int j = 0; j <= n; ++j) t[m][j] = 1.0;
  constexpr double kSmooth = 1e-4;  // weight of the second differences against area residuals / a
  for (int k = 1; k < m; ++k) {
    const double f = double(k) / m;
    std::vector<double>& tk = t[k];
    for (int j = 0; j <= n; ++j) {
      // (q - 1)/2 r^2 + r - f (1 + q)/2 = 0, the area fraction of a trapezoid at height fraction r.
      const double A = 0.5 * (q[j] - 1), C = -0.5 * f * (1 + q[j]);
      tk[j] = std::abs(A) < 1e-12 ? -C : (-1 + std::sqrt(1 - 4 * A * C)) / (2 * A);
    }
    // Gauss-Newton on tk[0..n-1] (tk[n] = tk[0]): residual_j = (Q_j - k a) / a, Q_j the area of
    // S_j P_j P_{j+1} S_{j+1}; plus sqrt(kSmooth) (t_{j-1} - 2 t_j + t_{j+1}) cyclically.
    auto residual = [&](const std::vector<double>& x, Eigen::VectorXd& r) {
      r.resize(2 * n);
      for (int j = 0; j < n; ++j) {
        const double tj = x[j], tj1 = x[(j + 1) % n];
        r[j] = (quad_area(sp.square[j], point(j, tj), point(j + 1, tj1), sp.square[j + 1]) - k * sp.a) / sp.a;
        r[n + j] = std::sqrt(kSmooth) * (x[(j + n - 1) % n] - 2 * x[j] + x[(j + 1) % n]);
      }
    };
    std::vector<double> x(tk.begin(), tk.begin() + n);
    Eigen::VectorXd r, r2;
    for (int it = 0; it < 20; ++it) {
      residual(x, r);
      Eigen::MatrixXd jac(2 * n, n);
      const double h = 1e-7;
      for (int c = 0; c < n; ++c) {
        std::vector<double> y = x;
        y[c] += h;
        residual(y, r2);
        jac.col(c) = (r2 - r) / h;
      }
      const Eigen::VectorXd step = (jac.transpose() * jac).ldlt().solve(-jac.transpose() * r);
      // Backtrack until the residual drops with every node strictly outside the previous ring and
      // inside the circle (coarse templates start far from the solution).
      bool accepted = false;
      for (double alpha = 1.0; alpha > 1e-6 && !accepted; alpha *= 0.5) {
        std::vector<double> y = x;
        bool inside = true;
        for (int c = 0; c < n; ++c) {
          y[c] += alpha * step[c];
          inside = inside && y[c] > t[k - 1][c] && y[c] < 1.0;
        }
        if (!inside) continue;
        residual(y, r2);
        if (r2.squaredNorm() < r.squaredNorm()) x = y, accepted = true;
      }
      if (!accepted || step.cwiseAbs().maxCoeff() < 1e-13) break;
    }
    for (int j = 0; j < n; ++j) tk[j] = x[j];
    tk[n] = tk[0];
  }
  return t;
}

}  // namespace

std::array<int, 2> ogrid_resolution(int target_count) {
  const int total = std::max(target_count, 5);
  std::array<int, 2> best{1, 1};
  double best_cost = std::numeric_limits<double>::infinity();
  for (int n = 1; n * n < total; ++n) {
    const int m = std::max({1, static_cast<int>(std::lround((total - double(n) * n) / (4.0 * n))),
                            static_cast<int>(std::ceil(0.15 * n))});
    const double cells = double(n) * n + 4.0 * n * m;
    const double a = std::numbers::pi / cells, h = std::sqrt(a), s = 0.5 * n * h;
    // Outer cells: mean width between the square's spacing and the circle's; radial height from
    // the square to the circle at mid-edge (1 - s) and on the diagonal (1 - sqrt(2) s), where the
    // equal-area cells are flattest. Cost: the worse of the two aspect ratios.
    const double width = 0.5 * (h + 0.5 * std::numbers::pi / n);
    const double mid = (1.0 - s) / m, diagonal = (1.0 - std::numbers::sqrt2 * s) / m;
    if (!(diagonal > 0)) continue;
    const double cost = std::max(std::abs(std::log(width / mid)), std::abs(std::log(width / diagonal))) +
                        2.0 * std::abs(std::log(cells / total));
    if (cost < best_cost) best_cost = cost, best = {n, m};
  }
  return best;
}

OGridTemplate make_ogrid(int n, int m) {
  if (n < 1 || m < 1 || m < 0.15 * n)
    throw InputError("bad-resolution", "make_ogrid: need n >= 1 and m >= max(1, 0.15 n), got n = " +
                                           std::to_string(n) + ", m = " + std::to_string(m));
  const Spokes sp = solve_spokes(n, m);
  const auto t = solve_rings(n, m, sp);
  OGridTemplate g;
  g.n = n;
  g.m = m;
  g.half_side = sp.s;
  g.cell_area = sp.a;
  const int row = n + 1, ring_base = row * row, around = 4 * n;
  g.nodes.resize(ring_base + around * m);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) g.nodes[j * row + i] = {-sp.s + 2.0 * sp.s * i / n, -sp.s + 2.0 * sp.s * j / n};
  // Ring 0 is the square's boundary, counter-clockwise from (s, -s).
  auto ring_node = [&](int k, int p) -> int {
    p %= around;
    if (k > 0) return ring_base + (k - 1) * around + p;
    const int b = p / n, j = p % n;
    switch (b) {
      case 0: return j * row + n;
      case 1: return n * row + (n - j);
      case 2: return (n - j) * row;
      default: return j;
    }
  };
  for (int k = 1; k <= m; ++k)
    for (int p = 0; p < around; ++p) {
      const int b = p / n, j = p % n;
      Eigen::Vector2d q = k == m ? sp.circle[j] : Eigen::Vector2d(sp.square[j] + t[k][j] * (sp.circle[j] - sp.square[j]));
      for (int r = 0; r < b; ++r) q = Eigen::Vector2d(-q.y(), q.x());
      g.nodes[ring_node(k, p)] = q;
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) g.quads.push_back({j * row + i, j * row + i + 1, (j + 1) * row + i + 1, (j + 1) * row + i});
  for (int k = 0; k < m; ++k)
    for (int p = 0; p < around; ++p)
      g.quads.push_back({ring_node(k, p), ring_node(k + 1, p), ring_node(k + 1, p + 1), ring_node(k, p + 1)});
  for (int p = 0; p < around; ++p) g.boundary_nodes.push_back(ring_node(m, p));
  g.valence3_nodes = {n, n * row + n, n * row, 0};
  const std::vector<double> areas = ogrid_cell_areas(g);
  const auto [lo, hi] = std::minmax_element(areas.begin(), areas.end());
  if (!(*lo > 0) || !(*hi / *lo < kMaxAreaRatio))
    throw SolverError("ogrid", "make_ogrid: the ring equalisation failed for n = " + std::to_string(n) + ", m = " +
                                   std::to_string(m) + " (cell area max/min " + std::to_string(*hi / *lo) +
                                   "); coarse templates (n < ~16) are not supported yet");
  return g;
}

std::vector<double> ogrid_cell_areas(const OGridTemplate& grid) {
  std::vector<double> out;
  out.reserve(grid.quads.size());
  for (const auto& q : grid.quads)
    out.push_back(quad_area(grid.nodes[q[0]], grid.nodes[q[1]], grid.nodes[q[2]], grid.nodes[q[3]]));
  return out;
}

}  // namespace otquad
