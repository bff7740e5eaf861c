// O-grid template on the unit disk with equal-area cells.
//
// Construction (a the common cell area, block 0 the right block; the other three are its
// rotations by 90 degrees, so the template has the square's symmetry):
//  1. Central block: the n x n grid of the square [-s, s]^2, its sides bowed outward by the
//     parabola x' = x (1 + b (1 - (y/s)^2)), y' = y (1 + b (1 - (x/s)^2)) (b = OGridOptions::bulge).
//     A straight square meets the ring blocks at 90/135/135 degrees at its corners; bowing turns
//     each side by atan(2 b) there, so b = tan(15 deg) / 2 gives 120/120/120. It also takes radial
//     room from mid-side, where the rings are tallest, which evens the outer cells' heights.
//  2. Spokes: straight segments from the block's boundary nodes S_j (j = 0..n on the right side,
//     j = 0 and n on the diagonals) to circle nodes C_j, spaced by a trapezoid model of each strip
//     (model_spokes). s is tied to a by "the central polygon has area n^2 a", a = (area of the
//     4n-gon of the C_j) / N.
//  3. Rings: initial nodes on the spokes from a trapezoid model of each strip (width growing
//     linearly from the square's spacing to the circle's).
//  4. Equal areas: a minimum-norm Gauss-Newton projection of all interior nodes (2D, boundary
//     fixed) onto "every cell has area a", which also evens the bowed central block's cells.
//     Restricting ring nodes to their spokes, as before, made the per-ring system square and
//     near-singular (the alternating mode t_j = (-1)^j barely changes the areas) and it failed on
//     coarse templates; sliding nodes along the rings controls exactly that mode, so J J^T is well
//     conditioned (4 Gauss-Newton steps to 1e-9 measured up to n = 182). One cell's equation is
//     dropped: the sum of all areas is the fixed boundary polygon's, so the equations are
//     dependent. Only a quarter of the nodes and cells enter, by the rotation symmetry.
#include "core/quad/ogrid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "core/common/errors.h"

namespace otquad {

namespace {

constexpr double kMaxAreaRatio = 1.01;  // max / min cell area accepted from the equalisation
// Relative area error where the projection stops: Gauss-Newton converges quadratically (0.2, 1e-2,
// 4e-5, 4e-10 measured for n = 115), and rounding floors near 1e-12.
constexpr double kAreaTolerance = 1e-9;

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

double quad_area(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, const Eigen::Vector2d& d) {
  return 0.5 * (cross2(a, b) + cross2(b, c) + cross2(c, d) + cross2(d, a));
}

Eigen::Vector2d on_circle(double phi) { return {std::cos(phi), std::sin(phi)}; }

// The bowed central block: a point of the square [-s, s]^2 (corners and centre fixed).
Eigen::Vector2d bulge_point(double x, double y, double s, double b) {
  return {x * (1 + b * (1 - (y / s) * (y / s))), y * (1 + b * (1 - (x / s) * (x / s)))};
}

// Area of the central block's boundary polygon for s = 1 (it scales with s^2).
double unit_block_area(int n, double b) {
  double area = 0;
  for (int j = 0; j < n; ++j) {  // right side, then the rotations: 4 times the fan from the origin
    const double y0 = -1.0 + 2.0 * j / n, y1 = -1.0 + 2.0 * (j + 1) / n;
    area += 0.5 * cross2(bulge_point(1, y0, 1, b), bulge_point(1, y1, 1, b));
  }
  return 4 * area;
}

struct Spokes {
  double a = 0, s = 0;
  std::vector<Eigen::Vector2d> square, circle;  // j = 0..n, block 0
};

// Spokes from a strip model: strip j between the block's side segment S_j S_{j+1} (width w_s,
// radial room h from its midpoint to the circle) gets the circle chord w_c of a trapezoid of area
// m a, w_c = 2 m a / h - w_s; the chords are then scaled to fill the quarter circle. Solving the
// strips' areas exactly instead (bisection spoke by spoke, as before) is a shooting problem along
// the same near-free alternating mode as the rings: it lost the square's symmetry and, for some
// n (8, 13), ran off to a 180 degree gap. The projection makes the areas exact anyway; here only
// a smooth, symmetric boundary is needed. A few fixed-point rounds tie s to a = total / N.
Spokes model_spokes(int n, int m, double b) {
  Spokes sp;
  const double cells = double(n) * n + 4.0 * n * m, unit = unit_block_area(n, b);
  sp.a = std::numbers::pi / cells;
  sp.square.resize(n + 1);
  sp.circle.resize(n + 1);
  for (int round = 0; round < 8; ++round) {
    sp.s = std::sqrt(double(n) * n * sp.a / unit);
    for (int j = 0; j <= n; ++j) sp.square[j] = bulge_point(sp.s, -sp.s + 2.0 * sp.s * j / n, sp.s, b);
    std::vector<double> chord(n);
    double sum = 0;
    for (int j = 0; j < n; ++j) {
      const double ws = (sp.square[j + 1] - sp.square[j]).norm();
      const double h = std::max(1.0 - (0.5 * (sp.square[j] + sp.square[j + 1])).norm(), 1e-3);
      chord[j] = std::max(2.0 * m * sp.a / h - ws, 0.25 * ws);
      sum += chord[j];
    }
    double phi = -0.25 * std::numbers::pi;
    sp.circle[0] = on_circle(phi);
    for (int j = 0; j < n; ++j) {
      phi += 0.5 * std::numbers::pi * chord[j] / sum;
      sp.circle[j + 1] = on_circle(j + 1 == n ? 0.25 * std::numbers::pi : phi);
    }
    double total = 0;  // the 4n-gon: four rotated copies of block 0's fan
    for (int j = 0; j < n; ++j) total += 2.0 * cross2(sp.circle[j], sp.circle[j + 1]);
    sp.a = total / cells;
  }
  return sp;
}

// Initial ring parameters t[k][j] along spoke j (k = 0..m, j = 0..n): the trapezoid model.
std::vector<std::vector<double>> initial_rings(int n, int m, const Spokes& sp) {
  std::vector<double> q(n + 1);  // width ratio circle spacing / square spacing around spoke j
  for (int j = 0; j <= n; ++j) {
    const int left = j == 0 ? 0 : j - 1, right = j == n ? n - 1 : j;  // strips beside spoke j (mirror at the diagonals)
    const double outer = (sp.circle[left + 1] - sp.circle[left]).norm() + (sp.circle[right + 1] - sp.circle[right]).norm();
    const double inner = (sp.square[left + 1] - sp.square[left]).norm() + (sp.square[right + 1] - sp.square[right]).norm();
    q[j] = outer / inner;
  }
  std::vector<std::vector<double>> t(m + 1, std::vector<double>(n + 1, 0.0));
  for (int k = 1; k <= m; ++k)
    for (int j = 0; j <= n; ++j) {
      // (q - 1)/2 r^2 + r - f (1 + q)/2 = 0, the area fraction f of a trapezoid at height fraction r.
      const double f = double(k) / m, A = 0.5 * (q[j] - 1), C = -0.5 * f * (1 + q[j]);
      t[k][j] = std::abs(A) < 1e-12 ? -C : (-1 + std::sqrt(1 - 4 * A * C)) / (2 * A);
    }
  return t;
}

// The template's 90-degree rotation symmetry: node v is R^turns[v] (R the rotation by +90
// degrees) of its orbit's representative rep[v]; only representative nodes are unknowns and only
// representative cells (one per orbit) are equations, a quarter of the full system (the
// factorisation dominates the cost and grows faster than linearly).
struct Symmetry {
  std::vector<int> rep, turns;  // per node
  std::vector<int> cells;       // one cell per orbit, ascending
};

Eigen::Vector2d rotate(Eigen::Vector2d p, int turns) {
  for (int t = 0; t < (turns % 4 + 4) % 4; ++t) p = Eigen::Vector2d(-p.y(), p.x());
  return p;
}

template <class Rotate>
void orbits(int count, Rotate&& rot, std::vector<int>& rep, std::vector<int>* turns) {
  rep.resize(count);
  if (turns) turns->resize(count);
  for (int v = 0; v < count; ++v) {
    int best = v;
    for (int u = rot(v); u != v; u = rot(u)) best = std::min(best, u);
    rep[v] = best;
    if (!turns) continue;
    int t = 0;
    for (int u = best; u != v; u = rot(u)) ++t;
    (*turns)[v] = t;
  }
}

// Residuals area_c / a - 1 of the representative cells but the last (see 4. above).
void area_residuals(const std::vector<Eigen::Vector2d>& x, const std::vector<std::array<int, 4>>& quads,
                    const Symmetry& sym, double a, Eigen::VectorXd& r) {
  r.resize(static_cast<Eigen::Index>(sym.cells.size()) - 1);
  for (Eigen::Index c = 0; c < r.size(); ++c) {
    const auto& q = quads[sym.cells[c]];
    r[c] = quad_area(x[q[0]], x[q[1]], x[q[2]], x[q[3]]) / a - 1.0;
  }
}

bool all_positive(const std::vector<Eigen::Vector2d>& x, const std::vector<std::array<int, 4>>& quads) {
  for (const auto& q : quads)
    if (!(quad_area(x[q[0]], x[q[1]], x[q[2]], x[q[3]]) > 0)) return false;
  return true;
}

// Minimum-norm Gauss-Newton onto equal areas over the representative nodes (var[rep] >= 0; the
// others stay put), every node kept the rotation of its representative. Returns the final max
// |area / a - 1| over all cells.
double project_equal_area(std::vector<Eigen::Vector2d>& x, const std::vector<std::array<int, 4>>& quads,
                          const Symmetry& sym, const std::vector<int>& var, int num_vars, double a) {
  using Sparse = Eigen::SparseMatrix<double>;
  const Eigen::Index rows = static_cast<Eigen::Index>(sym.cells.size()) - 1;
  for (size_t v = 0; v < x.size(); ++v) x[v] = rotate(x[sym.rep[v]], sym.turns[v]);  // exactly symmetric
  Eigen::VectorXd r, r_trial;
  area_residuals(x, quads, sym, a, r);
  Eigen::SimplicialLDLT<Sparse> ldlt;
  Sparse jac;
  // The factorisation dominates (over half the time), so a factor is reused while it still cuts
  // the residual 20-fold per step (a chord step: the Jacobian barely moves near the solution).
  bool refactor = true, analysed = false;
  for (int it = 0; it < 40 && rows > 0; ++it) {
    const double before = r.lpNorm<Eigen::Infinity>();
    if (before < kAreaTolerance) break;
    if (refactor) {
      std::vector<Eigen::Triplet<double>> entries;
      entries.reserve(8 * rows);
      for (Eigen::Index c = 0; c < rows; ++c) {
        const auto& q = quads[sym.cells[c]];
        for (int k = 0; k < 4; ++k) {
          const int v = var[sym.rep[q[k]]];
          if (v < 0) continue;
          const Eigen::Vector2d &next = x[q[(k + 1) % 4]], &prev = x[q[(k + 3) % 4]];
          // d area / d x_v, pulled back to the representative: x_v = R^t x_rep.
          const Eigen::Vector2d grad = rotate({0.5 * (next.y() - prev.y()) / a, 0.5 * (prev.x() - next.x()) / a},
                                              -sym.turns[q[k]]);
          entries.emplace_back(c, 2 * v, grad.x());
          entries.emplace_back(c, 2 * v + 1, grad.y());
        }
      }
      jac.resize(rows, 2 * num_vars);
      jac.setFromTriplets(entries.begin(), entries.end());
      const Sparse normal = jac * jac.transpose();
      if (!analysed) ldlt.analyzePattern(normal), analysed = true;  // the template's pattern, fixed
      ldlt.factorize(normal);
      if (ldlt.info() != Eigen::Success) break;
    }
    const Eigen::VectorXd lambda = ldlt.solve(-r);
    const Eigen::VectorXd step = jac.transpose() * lambda;
    bool accepted = false;
    for (double alpha = 1.0; alpha > 1e-4 && !accepted; alpha *= 0.5) {
      std::vector<Eigen::Vector2d> y = x;
      for (size_t v = 0; v < x.size(); ++v) {
        const int u = var[sym.rep[v]];
        if (u >= 0) y[v] = rotate(x[sym.rep[v]] + alpha * step.segment<2>(2 * u), sym.turns[v]);
      }
      if (!all_positive(y, quads)) continue;
      area_residuals(y, quads, sym, a, r_trial);
      if (r_trial.squaredNorm() < r.squaredNorm()) x = std::move(y), r = r_trial, accepted = true;
    }
    if (!accepted && refactor) break;  // even a fresh Jacobian's step fails
    refactor = !accepted || r.lpNorm<Eigen::Infinity>() > 0.05 * before;
  }
  double worst = 0;
  for (const auto& q : quads) worst = std::max(worst, std::abs(quad_area(x[q[0]], x[q[1]], x[q[2]], x[q[3]]) / a - 1.0));
  return worst;
}

// Ring layers that bring an n x n central block to about `total` cells (n^2 + 4 n m).
int ring_layers_for(int total, int n) {
  return std::max({1, static_cast<int>(std::lround((total - double(n) * n) / (4.0 * n))),
                   static_cast<int>(std::ceil(kOGridMinRingRatio * n))});
}

}  // namespace

std::array<int, 2> ogrid_resolution(int target_count) {
  const int total = std::max(target_count, 5);
  std::array<int, 2> best{1, 1};
  double best_cost = std::numeric_limits<double>::infinity();
  for (int n = 1; n * n < total; ++n) {
    const int m = ring_layers_for(total, n);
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

std::vector<std::array<int, 2>> ogrid_shapes(int target_count) {
  const int total = std::max(target_count, 5);
  std::vector<std::array<int, 2>> shapes{ogrid_resolution(total)};
  const int n0 = shapes.front()[0];
  for (const double share : {5.0 / 6, 2.0 / 3, 5.0 / 9, 4.0 / 9}) {
    const int n = std::max(1, static_cast<int>(std::lround(share * n0)));
    const int m = ring_layers_for(total, n);
    if (std::none_of(shapes.begin(), shapes.end(), [n](const auto& s) { return s[0] == n; })) shapes.push_back({n, m});
  }
  return shapes;
}

bool is_ogrid_shape(int n, int m) { return n >= 1 && m >= 1 && m >= kOGridMinRingRatio * n; }

OGridTemplate make_ogrid(int n, int m, const OGridOptions& options) {
  if (!is_ogrid_shape(n, m))
    throw InputError("bad-resolution", "make_ogrid: need n >= 1 and m >= max(1, 0.15 n), got n = " +
                                           std::to_string(n) + ", m = " + std::to_string(m));
  if (!(options.bulge >= 0 && options.bulge <= 0.3))
    throw InputError("bad-ogrid-options", "make_ogrid: need 0 <= bulge <= 0.3, got " + std::to_string(options.bulge));
  const double b = options.bulge;
  const Spokes sp = model_spokes(n, m, b);
  const auto t = initial_rings(n, m, sp);
  OGridTemplate g;
  g.n = n;
  g.m = m;
  g.half_side = sp.s;
  const int row = n + 1, ring_base = row * row, around = 4 * n;
  g.nodes.resize(ring_base + around * m);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      g.nodes[j * row + i] = bulge_point(-sp.s + 2.0 * sp.s * i / n, -sp.s + 2.0 * sp.s * j / n, sp.s, b);
  // Ring 0 is the square's boundary, counter-clockwise from (s, -s).
  auto ring_node = [&](int k, int p) -> int {
    p %= around;
    if (k > 0) return ring_base + (k - 1) * around + p;
    const int blk = p / n, j = p % n;
    switch (blk) {
      case 0: return j * row + n;
      case 1: return n * row + (n - j);
      case 2: return (n - j) * row;
      default: return j;
    }
  };
  for (int k = 1; k <= m; ++k)
    for (int p = 0; p < around; ++p) {
      const int blk = p / n, j = p % n;
      Eigen::Vector2d q = k == m ? sp.circle[j] : Eigen::Vector2d(sp.square[j] + t[k][j] * (sp.circle[j] - sp.square[j]));
      for (int r = 0; r < blk; ++r) q = Eigen::Vector2d(-q.y(), q.x());
      g.nodes[ring_node(k, p)] = q;
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) g.quads.push_back({j * row + i, j * row + i + 1, (j + 1) * row + i + 1, (j + 1) * row + i});
  for (int k = 0; k < m; ++k)
    for (int p = 0; p < around; ++p)
      g.quads.push_back({ring_node(k, p), ring_node(k + 1, p), ring_node(k + 1, p + 1), ring_node(k, p + 1)});
  for (int p = 0; p < around; ++p) g.boundary_nodes.push_back(ring_node(m, p));
  g.valence3_nodes = {n, n * row + n, n * row, 0};

  // The boundary polygon fixes the total, so the common area is exactly total / N.
  double total = 0;
  for (size_t p = 0; p < g.boundary_nodes.size(); ++p)
    total += 0.5 * cross2(g.nodes[g.boundary_nodes[p]], g.nodes[g.boundary_nodes[(p + 1) % g.boundary_nodes.size()]]);
  g.cell_area = total / double(g.quads.size());
  // Rotation by +90 degrees: central node (i, j) -> (n - j, i), ring node (k, p) -> (k, p + n);
  // central cell (i, j) -> (n - 1 - j, i), ring cell (k, p) -> (k, p + n).
  auto rot_node = [&](int v) {
    if (v < ring_base) return (v % row) * row + (n - v / row);
    const int k = (v - ring_base) / around, p = (v - ring_base) % around;
    return ring_base + k * around + (p + n) % around;
  };
  auto rot_cell = [&](int c) {
    if (c < n * n) return (c % n) * n + (n - 1 - c / n);
    const int k = (c - n * n) / around, p = (c - n * n) % around;
    return n * n + k * around + (p + n) % around;
  };
  Symmetry sym;
  orbits(static_cast<int>(g.nodes.size()), rot_node, sym.rep, &sym.turns);
  std::vector<int> cell_rep;
  orbits(static_cast<int>(g.quads.size()), rot_cell, cell_rep, nullptr);
  for (int c = 0; c < static_cast<int>(g.quads.size()); ++c)
    if (cell_rep[c] == c) sym.cells.push_back(c);
  // Unknowns: representatives off the circle and not the centre node (its own rotation).
  std::vector<int> var(g.nodes.size(), -1);
  std::vector<char> fixed(g.nodes.size(), 0);
  for (int v : g.boundary_nodes) fixed[v] = 1;
  int num_vars = 0;
  for (int v = 0; v < static_cast<int>(g.nodes.size()); ++v)
    if (sym.rep[v] == v && !fixed[v] && rot_node(v) != v) var[v] = num_vars++;
  const double worst = project_equal_area(g.nodes, g.quads, sym, var, num_vars, g.cell_area);
  if (!(worst < kMaxAreaRatio - 1) || !all_positive(g.nodes, g.quads))
    throw SolverError("ogrid", "make_ogrid: the area equalisation failed for n = " + std::to_string(n) + ", m = " +
                                   std::to_string(m) + " (worst cell area off by " + std::to_string(100 * worst) +
                                   " %)");
  return g;
}

OGridTemplate rotate_ogrid(const OGridTemplate& grid, double radians) {
  OGridTemplate out = grid;
  const double c = std::cos(radians), s = std::sin(radians);
  for (auto& p : out.nodes) p = Eigen::Vector2d(c * p.x() - s * p.y(), s * p.x() + c * p.y());
  out.rotation = grid.rotation + radians;
  return out;
}

std::vector<double> ogrid_cell_areas(const OGridTemplate& grid) {
  std::vector<double> out;
  out.reserve(grid.quads.size());
  for (const auto& q : grid.quads)
    out.push_back(quad_area(grid.nodes[q[0]], grid.nodes[q[1]], grid.nodes[q[2]], grid.nodes[q[3]]));
  return out;
}

}  // namespace otquad
