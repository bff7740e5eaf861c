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
  // Boundary nodes counter-clockwise, starting at -pi/4.
  CHECK(std::atan2(g.nodes[g.boundary_nodes[0]].y(), g.nodes[g.boundary_nodes[0]].x()) == doctest::Approx(-M_PI / 4));
  for (size_t i = 0; i < g.boundary_nodes.size(); ++i) {
    const auto& p = g.nodes[g.boundary_nodes[i]];
    const auto& q = g.nodes[g.boundary_nodes[(i + 1) % g.boundary_nodes.size()]];
    CHECK(p.x() * q.y() - p.y() * q.x() > 0);
  }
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

TEST_CASE("make_ogrid: structure, equal cell areas, quality") {
  for (int target : {1000, 4000, 12000}) {
    const auto [n, m] = ogrid_resolution(target);
    CAPTURE(n);
    CAPTURE(m);
    const OGridTemplate g = make_ogrid(n, m);
    check_structure(g);
    const std::vector<double> areas = ogrid_cell_areas(g);
    const auto [lo, hi] = std::minmax_element(areas.begin(), areas.end());
    double total = 0;
    for (double a : areas) total += a;
    const QuadQuality q = measure_quad_quality(as_flat_quad_mesh(g));
    // The valence-3 corners: angles of the three quads there.
    std::printf("ogrid n=%3d m=%3d cells=%6zu area max/min=%.6f total/pi=%.5f sj min=%.3f angles %.1f..%.1f "
                "edge ratio max=%.2f\n",
                n, m, areas.size(), *hi / *lo, total / M_PI, q.scaled_jacobian.min, q.min_angle_deg.min,
                q.max_angle_deg.max, q.edge_ratio.max);
    CHECK(*lo > 0);
    CHECK(*hi / *lo < 1.01);
    CHECK(*hi == doctest::Approx(g.cell_area).epsilon(0.01));
    CHECK(q.non_positive_jacobian == 0);
    // Straight square: its corners have 90 + 135 + 135 degrees (the ideal 3 x 120 needs a bulged
    // central block, not done yet).
    CHECK(q.scaled_jacobian.min > 0.7);
    CHECK(q.min_angle_deg.min > 45);
    CHECK(q.max_angle_deg.max < 135.01);
  }
}

TEST_CASE("make_ogrid: coarse templates are equal-area or refused") {
  for (auto [n, m] : {std::array<int, 2>{2, 2}, {8, 4}}) {
    try {
      const OGridTemplate g = make_ogrid(n, m);
      check_structure(g);
      const auto areas = ogrid_cell_areas(g);
      CHECK(*std::max_element(areas.begin(), areas.end()) / *std::min_element(areas.begin(), areas.end()) < 1.05);
    } catch (const SolverError&) {
      MESSAGE("make_ogrid(" << n << ", " << m << ") refused");
    }
  }
}

TEST_CASE("make_ogrid: bad resolution") {
  CHECK_THROWS_AS(make_ogrid(0, 3), InputError);
  CHECK_THROWS_AS(make_ogrid(4, 0), InputError);
  CHECK_THROWS_AS(make_ogrid(40, 2), InputError);
}
