#include "tests/quad/ogrid_pullback_checks.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <doctest/doctest.h>
#include <Eigen/Geometry>

namespace otquad::testing {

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

}  // namespace

QuadQuality check_ogrid_pullback(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv,
                                 const std::vector<int>& boundary, const OGridTemplate& g, const QuadMesh& q,
                                 double radius, double min_agreeing, bool params_moved) {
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
    if (params_moved)
      CHECK(q.params[v].norm() <= radius * (1 + 1e-12));
    else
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
  CHECK(agree >= min_agreeing * static_cast<double>(q.quads.size()));
  return measure_quad_quality(q);
}

}  // namespace otquad::testing
