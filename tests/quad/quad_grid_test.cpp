#include <cmath>
#include <map>
#include <utility>

#include <doctest/doctest.h>
#include <Eigen/Geometry>

#include "core/common/errors.h"
#include "core/quad/quad_mesh.h"
#include "tests/quad/quad_test_helpers.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;
using namespace otquad::testing;

TEST_CASE("grid_resolution: near-square cells for the requested count") {
  CHECK(grid_resolution(100, 1.0) == std::array<int, 2>{10, 10});
  CHECK(grid_resolution(200, 2.0) == std::array<int, 2>{20, 10});
  CHECK(grid_resolution(20000, 0.5) == std::array<int, 2>{100, 200});
  CHECK(grid_resolution(1, 1.0) == std::array<int, 2>{1, 1});
  CHECK(grid_resolution(0, 1.0) == std::array<int, 2>{1, 1});
  // Very elongated domains keep at least one cell across.
  CHECK(grid_resolution(10, 1000.0) == std::array<int, 2>{100, 1});
  CHECK(grid_resolution(10, 0.001) == std::array<int, 2>{1, 10});
  for (double aspect : {0.3, 1.0, 1.7, 4.0}) {
    const auto [nx, ny] = grid_resolution(5000, aspect);
    const double cell_aspect = (aspect / nx) / (1.0 / ny);
    CHECK(cell_aspect == doctest::Approx(1.0).epsilon(0.05));
    CHECK(std::abs(nx * ny - 5000) < 0.05 * 5000);
  }
  CHECK_THROWS_AS(grid_resolution(10, 0.0), InputError);
}

TEST_CASE("pull_back_grid: identity parameterisation of a flat grid gives exactly the grid") {
  const GridCase c = make_grid_case(8, 4, 2.0, 1.0, false, false);
  PullbackStats stats;
  const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, 16, 8, &stats);
  CHECK(stats.nodes_outside == 0);
  REQUIRE(q.nodes.size() == 17u * 9u);
  REQUIRE(q.quads.size() == 16u * 8u);
  for (int j = 0; j <= 8; ++j)
    for (int i = 0; i <= 16; ++i) {
      const auto& p = q.nodes[j * 17 + i];
      CHECK(p.x() == doctest::Approx(i * 2.0 / 16).epsilon(1e-14));
      CHECK(p.y() == doctest::Approx(j * 1.0 / 8).epsilon(1e-14));
      CHECK(std::abs(p.z()) <= 1e-15);
      CHECK((q.params[j * 17 + i] - p.head<2>()).norm() <= 1e-14);
    }
  const QuadQuality quality = measure_quad_quality(q);
  CHECK(quality.scaled_jacobian.min == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(quality.scaled_jacobian.max == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(quality.non_positive_jacobian == 0);
  CHECK(quality.min_angle_deg.min == doctest::Approx(90.0).epsilon(1e-10));
  CHECK(quality.max_angle_deg.max == doctest::Approx(90.0).epsilon(1e-10));
  CHECK(quality.edge_ratio.max == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(quality.warp_deg.max <= 1e-10);
  CHECK(quality.scaled_jacobian.count == 128);
}

TEST_CASE("pull_back_grid: on a height field every node lies on its triangle") {
  const GridCase c = make_grid_case(30, 20, 1.5, 1.0, true, false);
  const auto [nx, ny] = grid_resolution(300, c.domain.width() / c.domain.height());
  PullbackStats stats;
  const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, nx, ny, &stats);
  CHECK(stats.nodes_outside == 0);
  check_nodes_in_their_triangles(c, q);
  check_structured(c, q);
  const QuadQuality quality = measure_quad_quality(q);
  CHECK(quality.non_positive_jacobian == 0);
  CHECK(quality.scaled_jacobian.min > 0.5);
}

TEST_CASE("pull_back_grid: a bijective warp of the domain still gives a structured mesh") {
  for (bool lifted : {false, true}) {
    CAPTURE(lifted);
    const GridCase c = make_grid_case(40, 24, 2.0, 1.0, lifted, true);
    for (auto [nx, ny] : {std::array<int, 2>{20, 10}, std::array<int, 2>{37, 13}, std::array<int, 2>{1, 1},
                          std::array<int, 2>{90, 50}}) {
      CAPTURE(nx);
      CAPTURE(ny);
      PullbackStats stats;
      const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, nx, ny, &stats);
      CHECK(stats.nodes_outside == 0);
      CHECK(q.nx == nx);
      CHECK(q.ny == ny);
      CHECK(q.nodes.size() == size_t(nx + 1) * (ny + 1));
      CHECK(q.quads.size() == size_t(nx) * ny);
      check_nodes_in_their_triangles(c, q);
      check_structured(c, q);
    }
  }
}

TEST_CASE("pull_back_grid: flat counter-clockwise input gives quads with +z normals") {
  const GridCase c = make_grid_case(40, 24, 2.0, 1.0, false, true);
  const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, 25, 12);
  for (const auto& quad : q.quads) {
    const Eigen::Vector3d n = (q.nodes[quad[2]] - q.nodes[quad[0]]).cross(q.nodes[quad[3]] - q.nodes[quad[1]]);
    CHECK(n.z() > 0);
  }
}

TEST_CASE("pull_back_grid: sides listed against the mesh orientation reverse the quads") {
  // Mirror the parameterisation (u -> W - u) and relabel sides so they still run from corner k
  // to corner k+1 of the domain: the uv triangles become clockwise, the quads must not.
  GridCase c = make_grid_case(20, 10, 2.0, 1.0, false, false);
  for (auto& p : c.uv) p.x() = 2.0 - p.x();
  const auto& old = c.sides;
  auto reversed = [](std::vector<int> v) { return std::vector<int>(v.rbegin(), v.rend()); };
  c.sides = {reversed(old[0]), reversed(old[3]), reversed(old[2]), reversed(old[1])};
  const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, 10, 5);
  for (const auto& quad : q.quads) {
    const Eigen::Vector3d n = (q.nodes[quad[2]] - q.nodes[quad[0]]).cross(q.nodes[quad[3]] - q.nodes[quad[1]]);
    CHECK(n.z() > 0);
  }
  check_structured(c, q);
}

TEST_CASE("pull_back_grid: nodes outside a shrunken parameterisation snap to the nearest triangle") {
  GridCase c = make_grid_case(20, 10, 2.0, 1.0, true, false);
  // Shrink the whole map towards the centre: a strip along the domain's sides is not covered.
  for (auto& p : c.uv) p = c.domain.center() + 0.9 * (p - c.domain.center());
  PullbackStats stats;
  const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, 20, 10, &stats);
  CHECK(stats.nodes_outside > 0);
  CHECK(stats.nodes_outside <= 2 * 21 + 2 * 11);
  for (size_t n = 0; n < q.nodes.size(); ++n) {
    REQUIRE(q.node_triangle[n] >= 0);
    REQUIRE(q.node_triangle[n] < c.mesh.num_faces());
    CHECK(q.nodes[n].allFinite());
  }
}

TEST_CASE("pull_back_grid: bad input gives specific errors") {
  const GridCase c = make_grid_case(4, 4, 1.0, 1.0, false, false);
  auto code_of = [](auto&& call) -> std::string {
    try {
      call();
    } catch (const InputError& e) {
      return e.code();
    }
    return "none";
  };
  CHECK(code_of([&] { pull_back_grid(c.mesh, c.uv, c.domain, c.sides, 0, 3); }) == "bad-resolution");
  CHECK(code_of([&] { pull_back_grid(c.mesh, {}, c.domain, c.sides, 3, 3); }) == "uv-size");
  CHECK(code_of([&] { pull_back_grid(c.mesh, c.uv, Box2{}, c.sides, 3, 3); }) == "bad-domain");
  auto sides = c.sides;
  sides[1].front() = 0;
  CHECK(code_of([&] { pull_back_grid(c.mesh, c.uv, c.domain, sides, 3, 3); }) == "bad-sides");
  sides = c.sides;
  std::swap(sides[0][1], sides[0][2]);
  CHECK(code_of([&] { pull_back_grid(c.mesh, c.uv, c.domain, sides, 3, 3); }) == "side-order");
  auto uv = c.uv;
  uv[3].x() = std::nan("");
  CHECK(code_of([&] { pull_back_grid(c.mesh, uv, c.domain, c.sides, 3, 3); }) == "uv-not-finite");
}

TEST_CASE("pull_back_grid: an irregular disk mesh mapped onto the square") {
  // disk_mesh(8): the outer ring has 48 vertices every 7.5 degrees, so the ones at 45 + 90 k
  // degrees exist; Fong's elliptical grid map takes the disk onto [-1, 1]^2 with them as corners.
  constexpr int kRings = 8, kOuter = 6 * kRings, kFirst = 1 + 3 * kRings * (kRings - 1);
  GridCase c;
  c.mesh = disk_mesh(kRings);
  c.domain = {{-1, -1}, {1, 1}};
  for (auto& p : c.mesh.positions) {
    const double u = p.x(), v = p.y(), s = 2 * std::sqrt(2.0);
    auto root = [](double a) { return std::sqrt(std::max(0.0, a)); };
    const double x = 0.5 * root(2 + u * u - v * v + s * u) - 0.5 * root(2 + u * u - v * v - s * u);
    const double y = 0.5 * root(2 - u * u + v * v + s * v) - 0.5 * root(2 - u * u + v * v - s * v);
    c.uv.emplace_back(x, y);
    p.z() = 0.3 * u * u - 0.2 * v;  // lift the surface, it must not matter
  }
  // Sides from the outer ring: corner k at ring index 30, 42, 6, 18 (225, 315, 45, 135 degrees).
  const int corner_index[4] = {30, 42, 6, 18};
  for (int k = 0; k < 4; ++k) {
    const int end = corner_index[(k + 1) % 4] % kOuter;
    for (int t = corner_index[k]; ; ++t) {
      const int id = kFirst + t % kOuter;
      c.sides[k].push_back(id);
      // The analytic map puts them on the side only up to rounding: snap exactly.
      Eigen::Vector2d& p = c.uv[id];
      if (k == 0) p.y() = -1;
      if (k == 1) p.x() = 1;
      if (k == 2) p.y() = 1;
      if (k == 3) p.x() = -1;
      if (t % kOuter == end && c.sides[k].size() > 1) break;
    }
  }
  for (int k = 0; k < 4; ++k) CHECK(c.sides[k].size() == 13u);
  for (const auto& f : c.mesh.faces) {
    const Eigen::Vector2d a = c.uv[f[0]], b = c.uv[f[1]], d = c.uv[f[2]];
    REQUIRE((b - a).x() * (d - a).y() - (b - a).y() * (d - a).x() > 0);
  }
  for (int n : {3, 10, 31}) {
    CAPTURE(n);
    PullbackStats stats;
    const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, n, n, &stats);
    CHECK(stats.nodes_outside == 0);
    check_nodes_in_their_triangles(c, q);
    check_structured(c, q);
  }
}
