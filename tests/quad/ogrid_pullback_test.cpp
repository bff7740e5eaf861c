#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>

#include <Eigen/Geometry>

#include "core/common/errors.h"
#include "core/conformal/disk_map.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"
#include "core/quad/ogrid.h"
#include "core/quad/ogrid_pullback.h"
#include "core/quad/quad_mesh.h"
#include "tests/quad/ogrid_pullback_checks.h"
#include "tests/support/procedural_meshes.h"
#include "tests/support/test_data.h"

using namespace otquad;

namespace {

DiskMap bundled_face_disk() {
  return map_to_disk(to_tri_mesh(read_polygon_soup(testing::bundled_data_dir() + "/human_face_5k.obj")));
}

}  // namespace

TEST_CASE("pull_back_ogrid: bundled face through its disk map") {
  const DiskMap map = bundled_face_disk();
  for (int target : {150, 400, 1500}) {
    const auto [n, m] = ogrid_resolution(target);
    CAPTURE(n);
    CAPTURE(m);
    const OGridTemplate g = make_ogrid(n, m);
    PullbackStats stats;
    const QuadMesh q = pull_back_ogrid(map.mesh, map.uv, map.boundary, g, 1.0, &stats);
    const QuadQuality quality = testing::check_ogrid_pullback(map.mesh, map.uv, map.boundary, g, q);
    std::printf("ogrid pull-back human_face_5k n=%d m=%d quads=%zu: sj min %.3f mean %.3f, angles %.1f..%.1f, "
                "edge ratio max %.2f, %d nodes outside, %.2f ms\n",
                n, m, q.quads.size(), quality.scaled_jacobian.min, quality.scaled_jacobian.mean,
                quality.min_angle_deg.min, quality.max_angle_deg.max, quality.edge_ratio.max, stats.nodes_outside,
                1e3 * stats.seconds);
    CHECK(quality.non_positive_jacobian == 0);
    CHECK(stats.nodes_outside == 0);
  }
}

TEST_CASE("pull_back_ogrid: flat disk of radius 2, mirrored map, any boundary start") {
  // The flat unit disk scaled to radius 2; uv = the positions, so the pull-back is the template.
  TriMesh disk = testing::disk_mesh(16);
  for (auto& p : disk.positions) p *= 2.0;
  std::vector<Eigen::Vector2d> uv;
  for (const auto& p : disk.positions) uv.emplace_back(p.x(), p.y());
  std::vector<int> boundary;
  for (int v = 0; v < disk.num_vertices(); ++v)
    if (std::abs(uv[v].norm() - 2.0) < 1e-12) boundary.push_back(v);
  std::sort(boundary.begin(), boundary.end(), [&](int a, int b) {
    return std::atan2(uv[a].y(), uv[a].x()) < std::atan2(uv[b].y(), uv[b].x());
  });
  std::rotate(boundary.begin(), boundary.begin() + 5, boundary.end());
  const auto [n, m] = ogrid_resolution(1000);
  const OGridTemplate g = make_ogrid(n, m);
  const QuadMesh q = pull_back_ogrid(disk, uv, boundary, g, 2.0);
  testing::check_ogrid_pullback(disk, uv, boundary, g, q, 2.0);
  // Interior nodes are exactly the scaled template; boundary nodes are on the 96-gon's edges.
  double worst = 0;
  for (size_t v = 0; v < g.nodes.size(); ++v)
    if (std::abs(g.nodes[v].norm() - 1.0) > 1e-9) worst = std::max(worst, (q.nodes[v].head<2>() - 2.0 * g.nodes[v]).norm());
  CHECK(worst < 1e-12);
  CHECK(q.quads[0] == g.quads[0]);

  // Through a locator built once, for several templates: the same mesh as each pull-back alone.
  const ParamLocator locator(disk, uv);
  for (const double turn : {0.0, 0.3}) {
    const OGridTemplate turned = rotate_ogrid(g, turn);
    const QuadMesh alone = pull_back_ogrid(disk, uv, boundary, turned, 2.0), shared = pull_back_ogrid(locator, boundary, turned, 2.0);
    CHECK(shared.quads == alone.quads);
    CHECK(shared.node_triangle == alone.node_triangle);
    double apart = 0;
    for (size_t v = 0; v < alone.nodes.size(); ++v) apart = std::max(apart, (shared.nodes[v] - alone.nodes[v]).norm());
    CHECK(apart == 0.0);
  }

  // Mirrored: uv = (x, -y) reverses orientation; the boundary then runs the other way in uv.
  std::vector<Eigen::Vector2d> mirrored = uv;
  for (auto& p : mirrored) p.y() = -p.y();
  std::vector<int> reversed(boundary.rbegin(), boundary.rend());
  const QuadMesh r = pull_back_ogrid(disk, mirrored, reversed, g, 2.0);
  testing::check_ogrid_pullback(disk, mirrored, reversed, g, r, 2.0);
  CHECK(r.quads[0] == std::array<int, 4>{g.quads[0][0], g.quads[0][3], g.quads[0][2], g.quads[0][1]});
}

TEST_CASE("pull_back_ogrid: bad input") {
  const TriMesh disk = testing::disk_mesh(6);
  std::vector<Eigen::Vector2d> uv;
  for (const auto& p : disk.positions) uv.emplace_back(p.x(), p.y());
  std::vector<int> boundary;
  for (int v = 0; v < disk.num_vertices(); ++v)
    if (std::abs(uv[v].norm() - 1.0) < 1e-12) boundary.push_back(v);
  std::sort(boundary.begin(), boundary.end(), [&](int a, int b) {
    return std::atan2(uv[a].y(), uv[a].x()) < std::atan2(uv[b].y(), uv[b].x());
  });
  const auto [n, m] = ogrid_resolution(1000);
  const OGridTemplate g = make_ogrid(n, m);
  auto code = [&](const TriMesh& mesh, const std::vector<Eigen::Vector2d>& u, const std::vector<int>& b,
                  const OGridTemplate& t, double radius) {
    try {
      pull_back_ogrid(mesh, u, b, t, radius);
    } catch (const InputError& e) {
      return e.code();
    }
    return std::string("none");
  };
  CHECK(code(disk, uv, boundary, g, 1.0) == "none");
  CHECK(code(disk, uv, boundary, g, 0.0) == "bad-radius");
  CHECK(code(disk, uv, boundary, g, std::nan("")) == "bad-radius");
  OGridTemplate broken = g;
  broken.quads[3][1] = -1;
  CHECK(code(disk, uv, boundary, broken, 1.0) == "bad-template");
  broken = g;
  broken.nodes[broken.boundary_nodes[2]] *= 0.5;
  CHECK(code(disk, uv, boundary, broken, 1.0) == "bad-template");
  std::vector<Eigen::Vector2d> short_uv(uv.begin(), uv.end() - 1);
  CHECK(code(disk, short_uv, boundary, g, 1.0) == "uv-size");
  std::vector<Eigen::Vector2d> nan_uv = uv;
  nan_uv[0].y() = std::numeric_limits<double>::infinity();
  CHECK(code(disk, nan_uv, boundary, g, 1.0) == "uv-not-finite");
  CHECK(code(disk, uv, {boundary[0], boundary[1]}, g, 1.0) == "bad-boundary");
  std::vector<int> out_of_range = boundary;
  out_of_range[1] = 100000;
  CHECK(code(disk, uv, out_of_range, g, 1.0) == "bad-boundary");
  CHECK(code(disk, uv, boundary, g, 2.0) == "boundary-off-circle");
  std::vector<Eigen::Vector2d> inside_uv = uv;
  inside_uv[boundary[4]] *= 0.99;
  CHECK(code(disk, inside_uv, boundary, g, 1.0) == "boundary-off-circle");
  std::vector<int> swapped = boundary;
  std::swap(swapped[3], swapped[4]);
  CHECK(code(disk, uv, swapped, g, 1.0) == "boundary-order");
  std::vector<int> clockwise(boundary.rbegin(), boundary.rend());
  CHECK(code(disk, uv, clockwise, g, 1.0) == "boundary-order");
  // Winding twice with every step still counter-clockwise.
  std::vector<int> wound;
  for (size_t i = 0; i < boundary.size(); i += 2) wound.push_back(boundary[i]);
  for (size_t i = 1; i < boundary.size(); i += 2) wound.push_back(boundary[i]);
  CHECK(code(disk, uv, wound, g, 1.0) == "boundary-order");
}
