#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "core/common/errors.h"
#include "core/quad/ogrid.h"
#include "core/quad/quad_mesh.h"

using namespace otquad;

namespace {

QuadMesh as_flat_quad_mesh(const OGridTemplate& g) {
  QuadMesh q;
  for (const auto& p : g.nodes) q.nodes.emplace_back(p.x(), p.y(), 0.0);
  q.params = g.nodes;
  q.quads = g.quads;
  return q;
}

// Counts, manifoldness (each edge in one or two quads, consistently oriented), valences, the
// boundary on the circle with every boundary node in two quads.
void check_structure(const OGridTemplate& g) {
  const int n = g.n, m = g.m;
  REQUIRE(g.nodes.size() == size_t((n + 1) * (n + 1) + 4 * n * m));
  REQUIRE(g.quads.size() == size_t(n * n + 4 * n * m));
  REQUIRE(g.boundary_nodes.size() == size_t(4 * n));
  std::map<std::pair<int, int>, int> directed;
  std::vector<int> quads_at(g.nodes.size(), 0);
  for (const auto& q : g.quads)
    for (int k = 0; k < 4; ++k) {
      ++directed[{q[k], q[(k + 1) % 4]}];
      ++quads_at[q[k]];
    }
  bool once = true;
  std::vector<char> on_boundary(g.nodes.size(), 0);
  for (const auto& [edge, count] : directed) {
    once = once && count == 1;  // the same directed edge twice = inconsistent orientation
    if (!directed.count({edge.second, edge.first})) on_boundary[edge.first] = on_boundary[edge.second] = 1;
  }
  CHECK(once);
  int boundary = 0, valence3 = 0, other = 0;
  for (size_t v = 0; v < g.nodes.size(); ++v) {
    if (on_boundary[v]) {
      ++boundary;
      CHECK(quads_at[v] == 2);
      CHECK(std::abs(g.nodes[v].norm() - 1.0) < 1e-12);
    } else if (quads_at[v] == 3) {
      ++valence3;
      CHECK(std::find(g.valence3_nodes.begin(), g.valence3_nodes.end(), int(v)) != g.valence3_nodes.end());
    } else {
      other += quads_at[v] != 4;
    }
  }
  CHECK(boundary == 4 * n);
  CHECK(valence3 == 4);
  CHECK(other == 0);
  for (int v : g.boundary_nodes) CHECK(on_boundary[v]);
  // Boundary nodes counter-clockwise, starting at -pi/4 turned by the template's rotation.
  const double start = std::atan2(g.nodes[g.boundary_nodes[0]].y(), g.nodes[g.boundary_nodes[0]].x());
  CHECK(std::abs(std::remainder(start - (-M_PI / 4 + g.rotation), 2 * M_PI)) < 1e-12);
  for (size_t i = 0; i < g.boundary_nodes.size(); ++i) {
    const auto& p = g.nodes[g.boundary_nodes[i]];
    const auto& q = g.nodes[g.boundary_nodes[(i + 1) % g.boundary_nodes.size()]];
    CHECK(p.x() * q.y() - p.y() * q.x() > 0);
  }
}

// The three quad angles (degrees) at each valence-3 node: min and max over the four nodes.
std::array<double, 2> corner_angles(const OGridTemplate& g) {
  double lo = 360, hi = 0;
  for (int v : g.valence3_nodes)
    for (const auto& q : g.quads)
      for (int k = 0; k < 4; ++k) {
        if (q[k] != v) continue;
        const Eigen::Vector2d a = g.nodes[q[(k + 1) % 4]] - g.nodes[v], b = g.nodes[q[(k + 3) % 4]] - g.nodes[v];
        const double angle = std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b)) * 180 / M_PI;
        lo = std::min(lo, angle);
        hi = std::max(hi, angle);
      }
  return {lo, hi};
}

struct TemplateStats {
  double area_ratio, sj_min, angle_min, angle_max, edge_ratio_max, corner_min, corner_max;
};

TemplateStats measure(const OGridTemplate& g) {
  const std::vector<double> areas = ogrid_cell_areas(g);
  const auto [lo, hi] = std::minmax_element(areas.begin(), areas.end());
  const QuadQuality q = measure_quad_quality(as_flat_quad_mesh(g));
  CHECK(q.non_positive_jacobian == 0);
  const auto corner = corner_angles(g);
  return {*hi / *lo, q.scaled_jacobian.min, q.min_angle_deg.min, q.max_angle_deg.max, q.edge_ratio.max, corner[0],
          corner[1]};
}

}  // namespace

TEST_CASE("ogrid_resolution: about the target count, outer cells near square") {
  for (int target : {20, 100, 1000, 4000, 20000}) {
    const auto [n, m] = ogrid_resolution(target);
    CAPTURE(target);
    CHECK(n >= 1);
    CHECK(m >= 1);
    const double cells = double(n) * n + 4.0 * n * m;
    CHECK(cells / target == doctest::Approx(1.0).epsilon(0.25));
  }
}

TEST_CASE("ogrid_shapes: the default first, then smaller central blocks of about the target count") {
  for (int target : {20, 100, 1000, 4000, 20000}) {
    CAPTURE(target);
    const auto shapes = ogrid_shapes(target);
    REQUIRE(!shapes.empty());
    CHECK(shapes.front() == ogrid_resolution(target));
    for (size_t k = 0; k < shapes.size(); ++k) {
      const auto [n, m] = shapes[k];
      CAPTURE(n);
      CHECK(is_ogrid_shape(n, m));
      if (k > 0) CHECK(n < shapes[k - 1][0]);
      CHECK((double(n) * n + 4.0 * n * m) / target == doctest::Approx(1.0).epsilon(0.25));
    }
  }
  CHECK(ogrid_shapes(4000).size() == 5);
}

TEST_CASE("make_ogrid: structure, equal cell areas, quality, straight square against bowed") {
  for (int target : {20, 50, 150, 200, 500, 1000, 4000, 12000}) {
    const auto [n, m] = ogrid_resolution(target);
    CAPTURE(n);
    CAPTURE(m);
    const OGridTemplate g = make_ogrid(n, m), straight = make_ogrid(n, m, OGridOptions{0.0});
    check_structure(g);
    check_structure(straight);
    double total = 0;
    for (double a : ogrid_cell_areas(g)) total += a;
    const TemplateStats b = measure(g), s = measure(straight);
    std::printf("ogrid n=%3d m=%3d cells=%6zu total/pi=%.5f | straight: area max/min=%.9f sj min=%.3f angles "
                "%.1f..%.1f edge ratio max=%.2f corners %.1f..%.1f | bowed: area max/min=%.9f sj min=%.3f angles "
                "%.1f..%.1f edge ratio max=%.2f corners %.1f..%.1f\n",
                n, m, g.quads.size(), total / M_PI, s.area_ratio, s.sj_min, s.angle_min, s.angle_max,
                s.edge_ratio_max, s.corner_min, s.corner_max, b.area_ratio, b.sj_min, b.angle_min, b.angle_max,
                b.edge_ratio_max, b.corner_min, b.corner_max);
    double polygon = 0;  // the cells tile the inscribed 4n-gon of the boundary nodes
    for (size_t p = 0; p < g.boundary_nodes.size(); ++p) {
      const Eigen::Vector2d a = g.nodes[g.boundary_nodes[p]], c = g.nodes[g.boundary_nodes[(p + 1) % g.boundary_nodes.size()]];
      polygon += 0.5 * (a.x() * c.y() - a.y() * c.x());
    }
    CHECK(total == doctest::Approx(polygon).epsilon(1e-12));
    CHECK(total / M_PI < 1.0);
    CHECK(total / M_PI > (n < 4 ? 0.85 : 0.97));
    for (const TemplateStats& t : {b, s}) {
      CHECK(t.area_ratio < 1.000001);
      CHECK(t.sj_min > 0.68);
      CHECK(t.angle_min > 49);
    }
    for (const double a : ogrid_cell_areas(g)) CHECK(a == doctest::Approx(g.cell_area).epsilon(1e-6));
    // Straight: the corner quads meet at about 90/135/135 (the projection moves the square's
    // nodes a little). Bowed: within 5 degrees of 120 (coarse templates: 15), and better shaped.
    CHECK(s.corner_min < 100);
    CHECK(s.corner_max > 130);
    const double off = std::max(120 - b.corner_min, b.corner_max - 120);
    CHECK(off < (n < 7 ? 15 : 5));
    CHECK(off < std::max(120 - s.corner_min, s.corner_max - 120) - 10);
    CHECK(b.sj_min > 0.79);
    CHECK(b.angle_max < 128);
    CHECK(b.edge_ratio_max < 4.7);
    CHECK(b.edge_ratio_max < s.edge_ratio_max);
  }
}

TEST_CASE("rotate_ogrid: the same cells turned; a quarter turn gives the same node set") {
  const OGridTemplate g = make_ogrid(12, 5);
  const double turn = 0.3;
  const OGridTemplate r = rotate_ogrid(g, turn);
  check_structure(r);
  CHECK(r.rotation == doctest::Approx(turn));
  CHECK(r.quads == g.quads);
  CHECK(r.boundary_nodes == g.boundary_nodes);
  const std::vector<double> before = ogrid_cell_areas(g), after = ogrid_cell_areas(r);
  for (size_t c = 0; c < before.size(); ++c) CHECK(after[c] == doctest::Approx(before[c]).epsilon(1e-12));
  for (size_t v = 0; v < g.nodes.size(); ++v) {
    CHECK(r.nodes[v].norm() == doctest::Approx(g.nodes[v].norm()).epsilon(1e-12));
    if (g.nodes[v].norm() > 1e-9) {
      double d = std::atan2(r.nodes[v].y(), r.nodes[v].x()) - std::atan2(g.nodes[v].y(), g.nodes[v].x());
      d = std::remainder(d - turn, 2 * M_PI);
      CHECK(std::abs(d) < 1e-12);
    }
  }
  // The 4-fold symmetry: every node of the quarter-turned template is a node of the unturned one.
  const OGridTemplate quarter = rotate_ogrid(g, M_PI / 2);
  for (const Eigen::Vector2d& p : quarter.nodes) {
    double nearest = INFINITY;
    for (const Eigen::Vector2d& q : g.nodes) nearest = std::min(nearest, (p - q).norm());
    CHECK(nearest < 1e-9);
  }
}

TEST_CASE("make_ogrid: coarse and unusual resolutions") {
  for (auto [n, m] : {std::array<int, 2>{1, 1}, {1, 40}, {2, 2}, {3, 1}, {8, 4}, {13, 6}, {24, 6}, {6, 20}, {40, 6}}) {
    CAPTURE(n);
    CAPTURE(m);
    const OGridTemplate g = make_ogrid(n, m);
    check_structure(g);
    const TemplateStats t = measure(g);
    CHECK(t.area_ratio < 1.000001);
    // The square's rotation symmetry: every node rotated by 90 degrees is a node.
    double worst = 0;
    for (const auto& p : g.nodes) {
      const Eigen::Vector2d r(-p.y(), p.x());
      double nearest = 1e300;
      for (const auto& q : g.nodes) nearest = std::min(nearest, (q - r).norm());
      worst = std::max(worst, nearest);
    }
    CHECK(worst < 1e-14);
  }
}

TEST_CASE("make_ogrid: bad resolution or options") {
  CHECK_THROWS_AS(make_ogrid(0, 3), InputError);
  CHECK_THROWS_AS(make_ogrid(4, 0), InputError);
  CHECK_THROWS_AS(make_ogrid(40, 2), InputError);
  CHECK_THROWS_AS(make_ogrid(8, 4, OGridOptions{-0.1}), InputError);
  CHECK_THROWS_AS(make_ogrid(8, 4, OGridOptions{std::nan("")}), InputError);
  CHECK_THROWS_AS(make_ogrid(8, 4, OGridOptions{0.5}), InputError);
}
