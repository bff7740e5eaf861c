#include "tests/quad/quad_test_helpers.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include <doctest/doctest.h>
#include <Eigen/Geometry>

#include "tests/support/procedural_meshes.h"

namespace otquad::testing {

GridCase make_grid_case(int nx, int ny, double width, double height, bool lifted, bool warped) {
  GridCase c;
  auto field = [=](double x, double y) {
    return 0.2 * std::sin(2 * M_PI * x / width) * std::cos(M_PI * y / height) + 0.1 * x * y;
  };
  c.mesh = lifted ? height_field_mesh(nx, ny, width, height, field) : grid_mesh(nx, ny, width, height);
  c.domain = {{0, 0}, {width, height}};
  for (const auto& p : c.mesh.positions) {
    const double x = p.x(), y = p.y();
    if (!warped) {
      c.uv.emplace_back(x, y);
      continue;
    }
    // du/dx >= 1 - 0.15 pi > 0 and the cross terms are small: a diffeomorphism of the
    // rectangle that keeps each side on itself but slides vertices along it.
    const double sx = std::sin(M_PI * x / width), sy = std::sin(M_PI * y / height);
    const double u = x + 0.1 * width * sx * (1 + 0.5 * std::cos(M_PI * y / height));
    const double v = y + 0.1 * height * sy * (1 + 0.5 * std::sin(M_PI * x / width));
    // Exact sides: sin(pi) is not exactly 0.
    c.uv.emplace_back(x == 0 || x == width ? x : u, y == 0 || y == height ? y : v);
  }
  auto id = [nx](int i, int j) { return j * (nx + 1) + i; };
  for (int i = 0; i <= nx; ++i) c.sides[0].push_back(id(i, 0));
  for (int j = 0; j <= ny; ++j) c.sides[1].push_back(id(nx, j));
  for (int i = nx; i >= 0; --i) c.sides[2].push_back(id(i, ny));
  for (int j = ny; j >= 0; --j) c.sides[3].push_back(id(0, j));
  return c;
}

namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

double distance_to_polyline(const Eigen::Vector3d& p, const TriMesh& mesh, const std::vector<int>& side) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t m = 0; m + 1 < side.size(); ++m) {
    const Eigen::Vector3d a = mesh.positions[side[m]], d = mesh.positions[side[m + 1]] - a;
    const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (a + t * d - p).norm());
  }
  return best;
}

}  // namespace

void check_nodes_in_their_triangles(const GridCase& c, const QuadMesh& q) {
  REQUIRE(q.node_triangle.size() == q.nodes.size());
  REQUIRE(q.params.size() == q.nodes.size());
  for (size_t n = 0; n < q.nodes.size(); ++n) {
    const int f = q.node_triangle[n];
    REQUIRE(f >= 0);
    REQUIRE(f < c.mesh.num_faces());
    const auto& face = c.mesh.faces[f];
    const Eigen::Vector2d a = c.uv[face[0]], b = c.uv[face[1]], d = c.uv[face[2]];
    const double area = cross2(b - a, d - a);
    const Eigen::Vector2d p = q.params[n];
    const double l1 = cross2(p - a, d - a) / area, l2 = cross2(b - a, p - a) / area, l0 = 1 - l1 - l2;
    CHECK(std::min({l0, l1, l2}) >= -1e-9);
    const Eigen::Vector3d expected =
        l0 * c.mesh.positions[face[0]] + l1 * c.mesh.positions[face[1]] + l2 * c.mesh.positions[face[2]];
    CHECK((q.nodes[n] - expected).norm() <= 1e-12);
  }
}

void check_structured(const GridCase& c, const QuadMesh& q, bool check_orientation) {
  const int nx = q.nx, ny = q.ny, row = nx + 1;
  REQUIRE(q.nodes.size() == size_t(row) * (ny + 1));
  REQUIRE(q.quads.size() == size_t(nx) * ny);

  std::vector<int> valence(q.nodes.size(), 0);
  std::map<std::pair<int, int>, int> undirected;
  std::set<std::pair<int, int>> directed;
  for (const auto& quad : q.quads) {
    CHECK(std::set<int>(quad.begin(), quad.end()).size() == 4);
    for (int k = 0; k < 4; ++k) {
      const int a = quad[k], b = quad[(k + 1) % 4];
      REQUIRE(a >= 0);
      REQUIRE(a < int(q.nodes.size()));
      ++valence[a];
      ++undirected[{std::min(a, b), std::max(a, b)}];
      // A consistently oriented manifold uses each directed edge once.
      CHECK(directed.insert({a, b}).second);
    }
  }
  auto on_border = [&](int n) {
    const int i = n % row, j = n / row;
    return i == 0 || i == nx || j == 0 || j == ny;
  };
  for (int n = 0; n < int(q.nodes.size()); ++n) {
    const int i = n % row, j = n / row;
    const bool corner = (i == 0 || i == nx) && (j == 0 || j == ny);
    CHECK(valence[n] == (corner ? 1 : on_border(n) ? 2 : 4));
  }
  for (const auto& [edge, count] : undirected) {
    const auto [a, b] = edge;
    const int ia = a % row, ja = a / row, ib = b % row, jb = b / row;
    const bool border_edge = (ja == jb && (ja == 0 || ja == ny)) || (ia == ib && (ia == 0 || ia == nx));
    CHECK(count == (border_edge ? 1 : 2));
  }

  // Border nodes on the 3D boundary polyline of their side; corners at the corner vertices.
  for (int n = 0; n < int(q.nodes.size()); ++n) {
    const int i = n % row, j = n / row;
    const double tol = 1e-12 * (1 + q.nodes[n].norm());
    if (j == 0) CHECK(distance_to_polyline(q.nodes[n], c.mesh, c.sides[0]) <= tol);
    if (i == nx) CHECK(distance_to_polyline(q.nodes[n], c.mesh, c.sides[1]) <= tol);
    if (j == ny) CHECK(distance_to_polyline(q.nodes[n], c.mesh, c.sides[2]) <= tol);
    if (i == 0) CHECK(distance_to_polyline(q.nodes[n], c.mesh, c.sides[3]) <= tol);
  }
  CHECK(q.nodes[0] == c.mesh.positions[c.sides[0].front()]);
  CHECK(q.nodes[nx] == c.mesh.positions[c.sides[1].front()]);
  CHECK(q.nodes[q.nodes.size() - 1] == c.mesh.positions[c.sides[2].front()]);
  CHECK(q.nodes[size_t(ny) * row] == c.mesh.positions[c.sides[3].front()]);

  // Orientation: each quad's normal agrees with the input normal under each of its nodes.
  if (!check_orientation) return;
  for (const auto& quad : q.quads) {
    const Eigen::Vector3d n = (q.nodes[quad[2]] - q.nodes[quad[0]]).cross(q.nodes[quad[3]] - q.nodes[quad[1]]);
    for (int k = 0; k < 4; ++k) {
      const auto& face = c.mesh.faces[q.node_triangle[quad[k]]];
      const Eigen::Vector3d fn = (c.mesh.positions[face[1]] - c.mesh.positions[face[0]])
                                     .cross(c.mesh.positions[face[2]] - c.mesh.positions[face[0]]);
      CHECK(n.dot(fn) > 0);
    }
  }
}

}  // namespace otquad::testing
