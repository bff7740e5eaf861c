#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/common/errors.h"
#include "core/quad/param_locator.h"
#include "tests/quad/quad_test_helpers.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;

namespace {

// The definition in the header, by exhaustive search: deepest containing triangle (lowest id among
// equal depths), else the nearest one (lowest id among equal distances).
ParamLocation brute_force(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv, const Eigen::Vector2d& p) {
  ParamLocation out;
  double best = -std::numeric_limits<double>::infinity();
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const auto& face = mesh.faces[f];
    std::array<double, 3> l;
    if (!param_barycentric(uv[face[0]], uv[face[1]], uv[face[2]], p, l)) continue;
    const double score = std::min({l[0], l[1], l[2]});
    if (score >= -kParamBaryTolerance && score > best) best = score, out.triangle = f, out.inside = true;
  }
  if (out.inside) return out;
  double nearest = std::numeric_limits<double>::infinity();
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const auto& face = mesh.faces[f];
    std::array<double, 3> l;
    const double d = param_closest_on_triangle(uv[face[0]], uv[face[1]], uv[face[2]], p, l);
    if (d < nearest) nearest = d, out.triangle = f, out.bary = l;
  }
  return out;
}

void check_location(const ParamLocation& where, int num_faces) {
  REQUIRE(where.triangle >= 0);
  REQUIRE(where.triangle < num_faces);
  double sum = 0;
  for (double l : where.bary) {
    CHECK(l >= 0);
    sum += l;
  }
  CHECK(sum == doctest::Approx(1.0).epsilon(1e-14));
}

}  // namespace

TEST_CASE("ParamLocator: agrees with exhaustive search inside, on edges and vertices, and outside") {
  const testing::GridCase c = testing::make_grid_case(12, 9, 2.0, 1.5, true, true);
  const ParamLocator locator(c.mesh, c.uv);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x(-0.3, 2.3), y(-0.3, 1.8);
  std::vector<Eigen::Vector2d> queries;
  for (int k = 0; k < 400; ++k) queries.emplace_back(x(rng), y(rng));
  // Far outside: past the fine grid's few rings, through the boundary edges' grid.
  std::uniform_real_distribution<double> fx(-4.0, 6.0), fy(-4.0, 5.5);
  for (int k = 0; k < 300; ++k) queries.emplace_back(fx(rng), fy(rng));
  for (int v = 0; v < c.mesh.num_vertices(); v += 7) queries.push_back(c.uv[v]);  // every face at v ties at 0
  for (int f = 0; f < c.mesh.num_faces(); f += 11)
    queries.push_back(0.5 * (c.uv[c.mesh.faces[f][0]] + c.uv[c.mesh.faces[f][1]]));  // on an edge
  int inside = 0, outside = 0;
  for (const auto& p : queries) {
    CAPTURE(p.transpose());
    const ParamLocation got = locator.locate(p), want = brute_force(c.mesh, c.uv, p);
    check_location(got, c.mesh.num_faces());
    CHECK(got.triangle == want.triangle);
    CHECK(got.inside == want.inside);
    (got.inside ? inside : outside) += 1;
    const auto& face = c.mesh.faces[got.triangle];
    const Eigen::Vector2d back = got.bary[0] * c.uv[face[0]] + got.bary[1] * c.uv[face[1]] + got.bary[2] * c.uv[face[2]];
    if (got.inside) {
      CHECK((back - p).norm() < 1e-12);
    } else {
      // The clamped point is the closest point of the domain: as far as the exhaustive answer's.
      const auto& wf = c.mesh.faces[want.triangle];
      const Eigen::Vector2d wb = want.bary[0] * c.uv[wf[0]] + want.bary[1] * c.uv[wf[1]] + want.bary[2] * c.uv[wf[2]];
      CHECK((back - p).norm() == doctest::Approx((wb - p).norm()).epsilon(1e-12));
    }
    const Eigen::Vector3d s = locator.surface_point(got);
    const Eigen::Vector3d expected = got.bary[0] * c.mesh.positions[face[0]] + got.bary[1] * c.mesh.positions[face[1]] +
                                     got.bary[2] * c.mesh.positions[face[2]];
    CHECK((s - expected).norm() < 1e-15);
  }
  CHECK(inside > 200);
  CHECK(outside > 300);
}

TEST_CASE("ParamLocator: far queries around a flat disk agree with exhaustive search") {
  const TriMesh disk = testing::disk_mesh(10);
  std::vector<Eigen::Vector2d> uv;
  for (const auto& p : disk.positions) uv.emplace_back(p.x(), p.y());
  const ParamLocator locator(disk, uv);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), radius(1.0, 4.0);
  for (int k = 0; k < 300; ++k) {
    const double t = angle(rng), r = radius(rng);
    const Eigen::Vector2d p(r * std::cos(t), r * std::sin(t));
    CAPTURE(p.transpose());
    const ParamLocation got = locator.locate(p), want = brute_force(disk, uv, p);
    CHECK(got.triangle == want.triangle);
    CHECK_FALSE(got.inside);
  }
  // Exactly radial from a boundary vertex: every face around it is at the same distance.
  for (int v = 0; v < disk.num_vertices(); ++v) {
    if (std::abs(uv[v].norm() - 1.0) > 1e-12) continue;
    const Eigen::Vector2d p = 3.0 * uv[v];
    CHECK(locator.locate(p).triangle == brute_force(disk, uv, p).triangle);
  }
}

TEST_CASE("ParamLocator: the identity map returns the surface point above the query") {
  const TriMesh mesh = testing::height_field_mesh(20, 20, 1.0, 1.0, [](double x, double y) { return x * y; });
  std::vector<Eigen::Vector2d> uv;
  for (const auto& p : mesh.positions) uv.emplace_back(p.x(), p.y());
  const ParamLocator locator(mesh, uv);
  for (double px : {0.0, 0.013, 0.5, 0.77, 1.0})
    for (double py : {0.0, 0.31, 0.999, 1.0}) {
      const ParamLocation where = locator.locate({px, py});
      CHECK(where.inside);
      const Eigen::Vector3d s = locator.surface_point(where);
      CHECK(std::abs(s.x() - px) < 1e-14);
      CHECK(std::abs(s.y() - py) < 1e-14);
    }
  // Slightly outside: the nearest point of the domain's boundary, clamped.
  const ParamLocation out = locator.locate({1.0 + 1e-6, 0.5});
  CHECK_FALSE(out.inside);
  check_location(out, mesh.num_faces());
  CHECK(locator.surface_point(out).x() == doctest::Approx(1.0).epsilon(1e-14));
  CHECK(locator.surface_point(out).y() == doctest::Approx(0.5).epsilon(1e-14));
  // Far away: still the nearest (the corner).
  const ParamLocation far = locator.locate({1e9, -1e9});
  check_location(far, mesh.num_faces());
  CHECK((locator.surface_point(far) - Eigen::Vector3d(1, 0, 0)).norm() < 1e-14);
}

TEST_CASE("ParamLocator: degenerate triangles are skipped for containment but not for nearest") {
  // A strip of two good triangles and two collapsed ones (a zero-area fan, and one with all three
  // vertices at one uv point).
  TriMesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {2, 0, 1}, {2, 1, 1}};
  mesh.faces = {{0, 1, 2}, {0, 2, 3}, {1, 4, 5}, {1, 5, 2}};
  std::vector<Eigen::Vector2d> uv = {{0, 0}, {1, 0}, {1, 1}, {0, 1}, {1, 0}, {1, 0}};
  const ParamLocator locator(mesh, uv);
  const ParamLocation a = locator.locate({0.75, 0.25});
  CHECK(a.inside);
  CHECK(a.triangle == 0);
  const ParamLocation b = locator.locate({1.2, 0.1});
  CHECK_FALSE(b.inside);
  check_location(b, mesh.num_faces());
  const ParamLocation c = locator.locate({1.0, 0.0});  // the collapsed point: a vertex of face 0
  CHECK(c.inside);
  CHECK(c.triangle == 0);
  // All triangles collapsed to a segment: nothing contains anything, nearest still works.
  std::vector<Eigen::Vector2d> flat = {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}, {5, 0}};
  const ParamLocator line(mesh, flat);
  const ParamLocation d = line.locate({1.5, 1.0});
  check_location(d, mesh.num_faces());
  CHECK_FALSE(d.inside);
}

TEST_CASE("ParamLocator: bad input") {
  const TriMesh mesh = testing::grid_mesh(2, 2, 1.0, 1.0);
  std::vector<Eigen::Vector2d> uv;
  for (const auto& p : mesh.positions) uv.emplace_back(p.x(), p.y());
  auto code = [](auto&& f) {
    try {
      f();
    } catch (const InputError& e) {
      return e.code();
    }
    return std::string("none");
  };
  std::vector<Eigen::Vector2d> short_uv(uv.begin(), uv.end() - 1);
  CHECK(code([&] { ParamLocator l(mesh, short_uv); }) == "uv-size");
  std::vector<Eigen::Vector2d> nan_uv = uv;
  nan_uv[3].x() = std::nan("");
  CHECK(code([&] { ParamLocator l(mesh, nan_uv); }) == "uv-not-finite");
  TriMesh empty = mesh;
  empty.faces.clear();
  CHECK(code([&] { ParamLocator l(empty, uv); }) == "empty-mesh");
  TriMesh broken = mesh;
  broken.faces[1][2] = 99;
  CHECK(code([&] { ParamLocator l(broken, uv); }) == "bad-face-index");
  const ParamLocator locator(mesh, uv);
  CHECK(locator.locate({std::nan(""), 0.0}).triangle == -1);
  CHECK(code([&] { locator.surface_point(ParamLocation{}); }) == "bad-location");
  CHECK(code([&] { locator.surface_point(ParamLocation{99, {1, 0, 0}, true}); }) == "bad-location");
}

TEST_CASE("ParamLocator: 20k queries on a 100k-triangle warped grid, inside and far outside") {
  // Correctness at size only: the locator's speed is measured by bench_quad, not here.
  const testing::GridCase c = testing::make_grid_case(224, 224, 1.0, 1.0, true, true);
  REQUIRE(c.mesh.num_faces() > 100000);
  const ParamLocator locator(c.mesh, c.uv);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.01, 1.01);
  std::vector<Eigen::Vector2d> queries(20000);
  for (auto& p : queries) p = {u(rng), u(rng)};
  int inside = 0;
  for (const auto& p : queries) inside += locator.locate(p).inside;
  CHECK(inside > 19000);
  CHECK(inside < 20000);
  for (int k = 1; k < 20000; k += 2000) CHECK(locator.locate(queries[k]).triangle == brute_force(c.mesh, c.uv, queries[k]).triangle);
  // Far outside (answered through the boundary-edge grid).
  for (auto& p : queries) p = (3.0 * p.array() - 1.0).matrix();  // in [-1.03, 2.03]^2, mostly outside
  for (int k = 0; k < 20000; k += 2000) CHECK(locator.locate(queries[k]).triangle == brute_force(c.mesh, c.uv, queries[k]).triangle);
}
