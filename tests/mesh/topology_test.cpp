#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>

#include "core/mesh/parameterization_check.h"
#include "core/mesh/topology.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;
using otquad::testing::disk_mesh;
using otquad::testing::grid_mesh;

TEST_CASE("build_edge_topology: grid counts, consistency and Euler characteristic") {
  const TriMesh mesh = grid_mesh(4, 3, 4.0, 3.0);
  const EdgeTopology topo = build_edge_topology(mesh);
  // A 4x3 grid: horizontal 4*4, vertical 5*3, diagonals 12.
  CHECK(topo.edge_vertices.size() == 16 + 15 + 12);
  CHECK(mesh.num_vertices() - static_cast<int>(topo.edge_vertices.size()) + mesh.num_faces() == 1);
  int boundary = 0;
  for (std::size_t e = 0; e < topo.edge_vertices.size(); ++e) {
    CHECK(topo.edge_vertices[e][0] < topo.edge_vertices[e][1]);
    CHECK(topo.edge_faces[e][0] >= 0);
    if (topo.edge_faces[e][1] < 0) ++boundary;
    if (e > 0) CHECK(topo.edge_vertices[e - 1] < topo.edge_vertices[e]);
  }
  CHECK(boundary == 2 * (4 + 3));
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int e = topo.face_edges[f][k];
      REQUIRE(e >= 0);
      const auto& t = mesh.faces[f];
      const std::set<int> want{t[(k + 1) % 3], t[(k + 2) % 3]};
      CHECK(want == std::set<int>(topo.edge_vertices[e].begin(), topo.edge_vertices[e].end()));
      CHECK((topo.edge_faces[e][0] == f || topo.edge_faces[e][1] == f));
    }
}

TEST_CASE("boundary_loop: disk boundary in face order, surface on the left") {
  const TriMesh mesh = disk_mesh(3);
  const std::vector<int> loop = boundary_loop(mesh);
  REQUIRE(loop.size() == 18);
  // Every consecutive pair is an edge used by a face in that same direction.
  std::set<std::pair<int, int>> half_edges;
  for (const auto& t : mesh.faces)
    for (int k = 0; k < 3; ++k) half_edges.insert({t[k], t[(k + 1) % 3]});
  for (std::size_t i = 0; i < loop.size(); ++i)
    CHECK(half_edges.count({loop[i], loop[(i + 1) % loop.size()]}) == 1);
  // Counter-clockwise faces give a counter-clockwise outer loop: positive signed area.
  double twice_area = 0;
  for (std::size_t i = 0; i < loop.size(); ++i) {
    const auto& p = mesh.positions[loop[i]];
    const auto& q = mesh.positions[loop[(i + 1) % loop.size()]];
    twice_area += p.x() * q.y() - q.x() * p.y();
  }
  CHECK(twice_area > 0);
}

TEST_CASE("boundary_loop: closed mesh has none") {
  TriMesh tet;
  tet.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tet.faces = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  CHECK(boundary_loop(tet).empty());
  const EdgeTopology topo = build_edge_topology(tet);
  CHECK(topo.edge_vertices.size() == 6);
  for (const auto& ef : topo.edge_faces) CHECK(ef[1] >= 0);
}

TEST_CASE("face_areas and vertex_areas: sum to the grid's area") {
  const TriMesh mesh = grid_mesh(5, 2, 2.5, 1.0);
  const auto fa = face_areas(mesh);
  const auto va = vertex_areas(mesh);
  CHECK(std::accumulate(fa.begin(), fa.end(), 0.0) == doctest::Approx(2.5));
  CHECK(std::accumulate(va.begin(), va.end(), 0.0) == doctest::Approx(2.5));
  for (double a : fa) CHECK(a == doctest::Approx(0.125));
}

TEST_CASE("orient2d_exact: signs, exact collinearity, non-finite") {
  CHECK(orient2d_exact({0, 0}, {1, 0}, {0, 1}) == 1);
  CHECK(orient2d_exact({0, 0}, {0, 1}, {1, 0}) == -1);
  CHECK(orient2d_exact({0, 0}, {1, 1}, {2, 2}) == 0);
  // Points nearly collinear where the naive double determinant rounds to the wrong answer.
  const Eigen::Vector2d a(0.5, 0.5), b(12, 12), c(24, 24);
  CHECK(orient2d_exact(a, b, c) == 0);
  const double eps = std::ldexp(1.0, -50);
  // Above the line y = x is to the left of b -> c.
  CHECK(orient2d_exact({0.5, 0.5 + eps}, b, c) == 1);
  CHECK(orient2d_exact({0.5, 0.5 - eps}, b, c) == -1);
  CHECK(orient2d_exact({0, 0}, {NAN, 0}, {0, 1}) == 0);
}

TEST_CASE("non_positive_faces: flags inverted and flat images") {
  const TriMesh mesh = grid_mesh(2, 2, 1.0, 1.0);
  std::vector<Eigen::Vector2d> uv;
  for (const auto& p : mesh.positions) uv.emplace_back(p.x(), p.y());
  CHECK(non_positive_faces(mesh.faces, uv).empty());
  uv[4] = Eigen::Vector2d(2.0, 2.0);  // the centre jumps outside: some faces flip
  const auto bad = non_positive_faces(mesh.faces, uv);
  CHECK(!bad.empty());
  for (int f : bad) CHECK(std::find(mesh.faces[f].begin(), mesh.faces[f].end(), 4) != mesh.faces[f].end());
  std::vector<Eigen::Vector2d> flat(uv.size(), Eigen::Vector2d(0, 0));
  CHECK(non_positive_faces(mesh.faces, flat).size() == mesh.faces.size());
}
