#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>

#include "core/common/errors.h"
#include "core/conformal/disk_map.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/parameterization_check.h"
#include "core/mesh/topology.h"
#include "core/mesh/validate.h"
#include "tests/support/procedural_meshes.h"
#include "tests/support/test_data.h"

using namespace otquad;

namespace {

// The invariants of every returned map: boundary exactly on the circle, counter-clockwise in loop
// order and winding once; nothing inverted (exact predicate); interior strictly inside.
void check_disk(const DiskMap& map) {
  REQUIRE(map.uv.size() == map.mesh.positions.size());
  CHECK(map.boundary == boundary_loop(map.mesh));
  std::vector<char> on_boundary(map.mesh.num_vertices(), 0);
  for (int v : map.boundary) on_boundary[v] = 1;
  double turned = 0, worst_radius = 0;
  bool increasing = true;
  for (size_t i = 0; i < map.boundary.size(); ++i) {
    const Eigen::Vector2d p = map.uv[map.boundary[i]], q = map.uv[map.boundary[(i + 1) % map.boundary.size()]];
    worst_radius = std::max(worst_radius, std::abs(p.norm() - 1.0));
    const double d = std::remainder(std::atan2(q.y(), q.x()) - std::atan2(p.y(), p.x()), 2 * std::numbers::pi);
    increasing = increasing && d > 0;
    turned += d;
  }
  CHECK(worst_radius < 1e-12);
  CHECK(increasing);
  CHECK(turned == doctest::Approx(2 * std::numbers::pi));
  bool inside = true;
  for (int v = 0; v < map.mesh.num_vertices(); ++v)
    if (!on_boundary[v]) inside = inside && map.uv[v].norm() < 1.0;
  CHECK(inside);
  CHECK(non_positive_faces(map.mesh.faces, map.uv).empty());
  CHECK(map.report.inverted_triangles == 0);
}

}  // namespace

TEST_CASE("map_to_disk: a flat round disk maps to a similarity of itself") {
  const TriMesh disk = testing::disk_mesh(12);
  const DiskMap map = map_to_disk(disk);
  check_disk(map);
  CHECK(map.report.path == "cetm-newton");
  CHECK(map.report.split_ears == 0);
  CHECK(map.report.max_angle_error < 1e-10);
  CHECK(map.report.quasi_conformal.mean < 1.01);
  // A similarity: |uv| equals the input radius (the map is centred, the input disk is symmetric).
  double worst = 0;
  for (int v = 0; v < disk.num_vertices(); ++v)
    worst = std::max(worst, std::abs(map.uv[v].norm() - disk.positions[v].head<2>().norm()));
  CHECK(worst < 0.02);
  CHECK(map.report.centre_offset < 1e-4);
}

TEST_CASE("map_to_disk: a flat square and a curved height field") {
  SUBCASE("square") {
    const TriMesh square = testing::grid_mesh(20, 20, 1.0, 1.0);
    std::vector<int> faces_at(square.num_vertices(), 0);
    for (const auto& t : square.faces)
      for (int v : t) ++faces_at[v];
    int ears = 0;
    for (int v : boundary_loop(square)) ears += faces_at[v] == 1;
    const DiskMap map = map_to_disk(square);
    check_disk(map);
    CHECK(map.report.path.rfind("cetm-newton", 0) == 0);
    CHECK(map.report.max_angle_error < 1e-10);
    CHECK(map.report.split_ears == ears);
    CHECK(map.report.quasi_conformal.mean < 1.1);
    // The square's centre maps to (near) the disk's centre.
    const int centre = 10 * 21 + 10;
    CHECK(map.uv[centre].norm() < 0.02);
  }
  SUBCASE("height field") {
    const TriMesh mesh = testing::height_field_mesh(24, 16, 1.5, 1.0, [](double x, double y) {
      return 0.3 * std::sin(3 * x) * std::cos(2 * y);
    });
    const DiskMap map = map_to_disk(mesh);
    check_disk(map);
    CHECK(map.report.path.rfind("cetm-newton", 0) == 0);
    // Strongly curved for its resolution (the vertex-scaling metric is only discretely conformal).
    CHECK(map.report.quasi_conformal.mean < 1.15);
    CHECK(map.report.centre_offset < 1e-3);
  }
}

TEST_CASE("map_to_disk: the accelerated curvature rounds converge far below the default tolerance") {
  // The plain re-set only halves the curvature error per round: 1e-7 would take ~23 rounds, more
  // than the 12 allowed. The loosely solved intermediate rounds must not spoil the final solve.
  const TriMesh mesh = testing::height_field_mesh(24, 16, 1.5, 1.0, [](double x, double y) {
    return 0.3 * std::sin(3 * x) * std::cos(2 * y);
  });
  DiskMapOptions options;
  options.curvature_tolerance = 1e-7;
  const DiskMap map = map_to_disk(mesh, options);
  check_disk(map);
  CHECK(map.report.path.rfind("cetm-newton", 0) == 0);
  CHECK(map.report.curvature_rounds <= options.max_curvature_rounds);
  CHECK(map.report.curvature_change <= 1e-7);
  CHECK(map.report.max_angle_error < 1e-10);
  // Default tolerance: the same map to within the projection's slack, in fewer Newton steps.
  const DiskMap loose = map_to_disk(mesh);
  CHECK(loose.report.iterations < map.report.iterations);
  CHECK(loose.report.curvature_change <= DiskMapOptions{}.curvature_tolerance);
  double worst = 0;
  for (size_t v = 0; v < map.uv.size(); ++v) worst = std::max(worst, (map.uv[v] - loose.uv[v]).norm());
  CHECK(worst < 1e-3);
}

TEST_CASE("map_to_disk: the Floater fallback is bijective with the boundary on the circle") {
  const TriMesh mesh = testing::height_field_mesh(16, 12, 1.0, 1.0, [](double x, double y) { return x * y; });
  DiskMapOptions options;
  options.force_fallback = true;
  const DiskMap map = map_to_disk(mesh, options);
  check_disk(map);
  CHECK(map.report.path == "floater");
  CHECK(!map.report.fallback_reason.empty());
}

TEST_CASE("map_to_disk: bad input and cancellation") {
  TriMesh closed;  // a tetrahedron: no boundary
  closed.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  closed.faces = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  CHECK_THROWS_AS(map_to_disk(closed), InputError);
  TriMesh single;
  single.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  single.faces = {{0, 1, 2}};
  CHECK_THROWS_AS(map_to_disk(single), InputError);
  std::stop_source source;
  source.request_stop();
  CHECK_THROWS_AS(map_to_disk(testing::disk_mesh(4), {}, {}, source.get_token()), Cancelled);
}

TEST_CASE("map_to_disk: every shared disk mesh") {
  const auto dir = testing::shared_data_or_skip("map_to_disk: every shared disk mesh");
  if (!dir) return;
  for (const std::string& path : testing::shared_disk_meshes(*dir, false)) {
    CAPTURE(path);
    const TriMesh mesh = to_tri_mesh(read_polygon_soup(path));
    const DiskMap map = map_to_disk(mesh);
    const auto& r = map.report;
    std::printf("%-24s V=%6d path=%-22s its=%3d rounds=%2d dk=%.1e err=%.1e qc(mean/p95/max)=%.4f/%.3f/%.2f "
                "logA std=%.2f spread=%.2f |a|=%.3f ears=%d flat=%d %.2fs %s\n",
                std::filesystem::path(path).filename().c_str(), mesh.num_vertices(), r.path.c_str(), r.iterations,
                r.curvature_rounds, r.curvature_change, r.max_angle_error, r.quasi_conformal.mean,
                r.quasi_conformal.p95, r.quasi_conformal.max, r.log_area_ratio.std, r.log_scale_spread,
                r.mobius_shift, r.split_ears, r.split_flat, r.seconds, r.fallback_reason.c_str());
    check_disk(map);
    if (r.path.rfind("cetm-newton", 0) == 0) {
      CHECK(r.max_angle_error < 1e-10);
      CHECK(r.quasi_conformal.mean < 1.1);
    }
  }
}
