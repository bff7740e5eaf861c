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
#include "tests/support/procedural_meshes.h"
#include "tests/support/test_data.h"

using namespace otquad;

namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

double distance_to_boundary(const Eigen::Vector3d& p, const TriMesh& mesh, const std::vector<int>& boundary) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < boundary.size(); ++i) {
    const Eigen::Vector3d a = mesh.positions[boundary[i]], d = mesh.positions[boundary[(i + 1) % boundary.size()]] - a;
    const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (a + t * d - p).norm());
  }
  return best;
}

Eigen::Vector3d face_normal(const TriMesh& mesh, int f) {
  const auto& face = mesh.faces[f];
  return (mesh.positions[face[1]] - mesh.positions[face[0]]).cross(mesh.positions[face[2]] - mesh.positions[face[0]]);
}

// The promises of pull_back_ogrid on a disk map: structure (valences, every boundary node in two
// quads), interior nodes interpolated in their triangles, boundary nodes on the boundary polyline,
// quads oriented like the surface. Returns the quality.
QuadQuality check_pullback(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv,
                           const std::vector<int>& boundary, const OGridTemplate& g, const QuadMesh& q,
                           double radius = 1.0) {
  REQUIRE(q.nodes.size() == g.nodes.size());
  REQUIRE(q.params.size() == g.nodes.size());
  REQUIRE(q.node_triangle.size() == g.nodes.size());
  REQUIRE(q.quads.size() == g.quads.size());
  CHECK(q.nx == 0);
  CHECK(q.ny == 0);
  Eigen::Vector3d lo = mesh.positions[0], hi = lo;
  for (const auto& p : mesh.positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const double tol = 1e-12 * (hi - lo).norm();
  std::vector<char> on_boundary(g.nodes.size(), 0);
  for (int v : g.boundary_nodes) on_boundary[v] = 1;
  double worst_boundary = 0, worst_interior = 0, worst_bary = 0;
  for (size_t v = 0; v < g.nodes.size(); ++v) {
    CHECK((q.params[v] - radius * g.nodes[v]).norm() < 1e-15 * radius);
    const int f = q.node_triangle[v];
    REQUIRE(f >= 0);
    REQUIRE(f < mesh.num_faces());
    if (on_boundary[v]) {
      worst_boundary = std::max(worst_boundary, distance_to_boundary(q.nodes[v], mesh, boundary));
      continue;
    }
    const auto& face = mesh.faces[f];
    const Eigen::Vector2d a = uv[face[0]], b = uv[face[1]], c = uv[face[2]], p = q.params[v];
    const double area = cross2(b - a, c - a);
    const double l1 = cross2(p - a, c - a) / area, l2 = cross2(b - a, p - a) / area, l0 = 1 - l1 - l2;
    worst_bary = std::min(worst_bary, std::min({l0, l1, l2}));
    const Eigen::Vector3d expected = l0 * mesh.positions[face[0]] + l1 * mesh.positions[face[1]] + l2 * mesh.positions[face[2]];
    worst_interior = std::max(worst_interior, (q.nodes[v] - expected).norm());
  }
  CHECK(worst_boundary <= tol);
  CHECK(worst_interior <= tol);
  CHECK(worst_bary >= -1e-9);

  std::map<std::pair<int, int>, int> directed;
  std::vector<int> quads_at(q.nodes.size(), 0);
  for (const auto& quad : q.quads)
    for (int k = 0; k < 4; ++k) ++directed[{quad[k], quad[(k + 1) % 4]}], ++quads_at[quad[k]];
  bool once = true;
  std::vector<char> edge_boundary(q.nodes.size(), 0);
  for (const auto& [edge, count] : directed) {
    once = once && count == 1;
    if (!directed.count({edge.second, edge.first})) edge_boundary[edge.first] = edge_boundary[edge.second] = 1;
  }
  CHECK(once);
  int valence3 = 0, other = 0, boundary_not_two = 0, boundary_count = 0;
  for (size_t v = 0; v < q.nodes.size(); ++v) {
    CHECK(edge_boundary[v] == on_boundary[v]);
    if (edge_boundary[v]) {
      ++boundary_count;
      boundary_not_two += quads_at[v] != 2;
    } else if (quads_at[v] == 3) {
      ++valence3;
    } else {
      other += quads_at[v] != 4;
    }
  }
  CHECK(boundary_count == static_cast<int>(g.boundary_nodes.size()));
  CHECK(boundary_not_two == 0);
  CHECK(valence3 == 4);
  CHECK(other == 0);

  // Orientation: the quad's Newell normal against the surface normal under its nodes.
  int agree = 0;
  for (const auto& quad : q.quads) {
    Eigen::Vector3d newell = Eigen::Vector3d::Zero(), surface = Eigen::Vector3d::Zero();
    for (int k = 0; k < 4; ++k) {
      newell += q.nodes[quad[k]].cross(q.nodes[quad[(k + 1) % 4]]);
      surface += face_normal(mesh, q.node_triangle[quad[k]]).normalized();
    }
    agree += newell.dot(surface) > 0;
  }
  CHECK(agree == static_cast<int>(q.quads.size()));
  return measure_quad_quality(q);
}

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
    OGridTemplate g;
    try {
      g = make_ogrid(n, m);
    } catch (const SolverError& e) {
      MESSAGE("make_ogrid(" << n << ", " << m << ") refused: " << e.what());
      continue;
    }
    PullbackStats stats;
    const QuadMesh q = pull_back_ogrid(map.mesh, map.uv, map.boundary, g, 1.0, &stats);
    const QuadQuality quality = check_pullback(map.mesh, map.uv, map.boundary, g, q);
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
  check_pullback(disk, uv, boundary, g, q, 2.0);
  // Interior nodes are exactly the scaled template; boundary nodes are on the 96-gon's edges.
  double worst = 0;
  for (size_t v = 0; v < g.nodes.size(); ++v)
    if (std::abs(g.nodes[v].norm() - 1.0) > 1e-9) worst = std::max(worst, (q.nodes[v].head<2>() - 2.0 * g.nodes[v]).norm());
  CHECK(worst < 1e-12);
  CHECK(q.quads[0] == g.quads[0]);

  // Mirrored: uv = (x, -y) reverses orientation; the boundary then runs the other way in uv.
  std::vector<Eigen::Vector2d> mirrored = uv;
  for (auto& p : mirrored) p.y() = -p.y();
  std::vector<int> reversed(boundary.rbegin(), boundary.rend());
  const QuadMesh r = pull_back_ogrid(disk, mirrored, reversed, g, 2.0);
  check_pullback(disk, mirrored, reversed, g, r, 2.0);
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
