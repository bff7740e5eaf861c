#include <doctest/doctest.h>

#include <cmath>

#include "core/common/errors.h"
#include "core/pipeline/fidelity.h"
#include "core/pipeline/quad_equidistribution.h"
#include "core/quad/quad_smoothing.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;

namespace {

// A flat unit square meshed finely, parameterised by itself, and a regular n x n quad grid on it:
// every quad has the same area, so with a non-uniform rho the promise is broken on purpose.
struct FlatCase {
  TriMesh mesh = testing::grid_mesh(40, 40, 1.0, 1.0);
  std::vector<Eigen::Vector2d> uv;
  std::vector<double> rho;
  QuadMesh quads;
};

FlatCase flat_case(int n, double amplitude) {
  FlatCase c;
  for (const auto& p : c.mesh.positions) {
    c.uv.emplace_back(p.x(), p.y());
    const double r2 = (p.x() - 0.4) * (p.x() - 0.4) + (p.y() - 0.55) * (p.y() - 0.55);
    c.rho.push_back(1.0 + amplitude * std::exp(-r2 / (2 * 0.15 * 0.15)));
  }
  const ParamLocator locator(c.mesh, c.uv);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector2d p(double(i) / n, double(j) / n);
      const ParamLocation where = locator.locate(p);
      c.quads.params.push_back(p);
      c.quads.nodes.push_back(locator.surface_point(where));
      c.quads.node_triangle.push_back(where.triangle);
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i;
      c.quads.quads.push_back({a, a + 1, a + n + 2, a + n + 1});
    }
  c.quads.nx = c.quads.ny = n;
  return c;
}

const Box2 kUnitSquare{Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1)};

}  // namespace

TEST_CASE("equidistribute_quads: a uniform grid under a 9:1 bump comes to follow rho") {
  FlatCase c = flat_case(16, 8.0);
  const ParamLocator locator(c.mesh, c.uv);
  const QuadMesh before = c.quads;
  const DensityFidelity fit_before = density_fidelity(c.quads, rho_at_nodes(c.quads, c.mesh, c.uv, c.rho));
  const EquidistributionReport report =
      equidistribute_quads(c.quads, locator, c.rho, rectangle_constraints(c.quads, kUnitSquare));
  const DensityFidelity fit = density_fidelity(c.quads, rho_at_nodes(c.quads, c.mesh, c.uv, c.rho));
  MESSAGE("std " << report.std_before << " -> " << report.std_after << " in " << report.steps << " steps; slope "
                 << fit_before.slope << " -> " << fit.slope << ", R^2 " << fit_before.r_squared << " -> "
                 << fit.r_squared);
  // Equal areas: no dependence on rho at all before.
  CHECK(std::abs(fit_before.slope) < 1e-6);
  CHECK(report.steps >= 1);
  CHECK(report.std_after < 0.25 * report.std_before);
  CHECK(fit.slope == doctest::Approx(-1.0).epsilon(0.1));
  CHECK(fit.r_squared >= 0.95);

  // The grid stays a valid layout: corners fixed, border nodes on their sides, quads convex, and
  // every node where the parameterisation puts its parameter.
  for (size_t i = 0; i < c.quads.nodes.size(); ++i) {
    const Eigen::Vector2d &p = c.quads.params[i], &p0 = before.params[i];
    const bool on_x = p0.x() == 0 || p0.x() == 1, on_y = p0.y() == 0 || p0.y() == 1;
    if (on_x && on_y) CHECK(p == p0);
    if (on_x) CHECK(p.x() == p0.x());
    if (on_y) CHECK(p.y() == p0.y());
    CHECK((c.quads.nodes[i] - Eigen::Vector3d(p.x(), p.y(), 0)).norm() < 1e-12);
  }
  for (const auto& q : c.quads.quads)
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d a = c.quads.params[q[(k + 1) % 4]] - c.quads.params[q[k]];
      const Eigen::Vector2d b = c.quads.params[q[(k + 3) % 4]] - c.quads.params[q[k]];
      CHECK(a.x() * b.y() - a.y() * b.x() > 0);
    }
}

TEST_CASE("equidistribute_quads: quads already following rho are left alone") {
  FlatCase c = flat_case(12, 0.0);
  const ParamLocator locator(c.mesh, c.uv);
  const QuadMesh before = c.quads;
  const EquidistributionReport report =
      equidistribute_quads(c.quads, locator, c.rho, rectangle_constraints(c.quads, kUnitSquare));
  CHECK(report.std_before < 1e-12);
  CHECK(report.steps == 0);
  CHECK(c.quads.params == before.params);
}

TEST_CASE("equidistribute_quads: mismatched inputs are refused") {
  FlatCase c = flat_case(4, 8.0);
  const ParamLocator locator(c.mesh, c.uv);
  const NodeConstraints constraints = rectangle_constraints(c.quads, kUnitSquare);
  std::vector<double> short_rho(c.rho.begin(), c.rho.end() - 1);
  CHECK_THROWS_AS(equidistribute_quads(c.quads, locator, short_rho, constraints), InputError);
  QuadMesh broken = c.quads;
  broken.quads[0][2] = 10000;
  CHECK_THROWS_AS(equidistribute_quads(broken, locator, c.rho, constraints), InputError);
  QuadMesh no_params = c.quads;
  no_params.params.pop_back();
  CHECK_THROWS_AS(equidistribute_quads(no_params, locator, c.rho, constraints), InputError);
}
