#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "core/mesh/parameterization_check.h"
#include "core/pipeline/boundary_conform.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;

namespace {
// Sides of an nx x ny grid mesh (vertex (i, j) = j (nx + 1) + i), counter-clockwise from (0, 0).
std::array<std::vector<int>, 4> grid_sides(int nx, int ny) {
  auto id = [nx](int i, int j) { return j * (nx + 1) + i; };
  std::array<std::vector<int>, 4> s;
  for (int i = 0; i <= nx; ++i) s[0].push_back(id(i, 0));
  for (int j = 0; j <= ny; ++j) s[1].push_back(id(nx, j));
  for (int i = nx; i >= 0; --i) s[2].push_back(id(i, ny));
  for (int j = ny; j >= 0; --j) s[3].push_back(id(0, j));
  return s;
}
std::vector<Eigen::Vector2d> flat_uv(const TriMesh& m) {
  std::vector<Eigen::Vector2d> uv;
  for (const auto& p : m.positions) uv.emplace_back(p.x(), p.y());
  return uv;
}
}  // namespace

TEST_CASE("snap_to_domain_boundary: corners on corners, sides on sides in strict order") {
  const TriMesh mesh = testing::grid_mesh(6, 4, 6.0, 4.0);
  auto uv = flat_uv(mesh);
  // Shrink everything towards the centre as centroids do, and swap two bottom vertices' order.
  for (auto& p : uv) p = Eigen::Vector2d(3, 2) + 0.8 * (p - Eigen::Vector2d(3, 2));
  std::swap(uv[2].x(), uv[3].x());
  const Box2 domain{Eigen::Vector2d(-0.3, -0.2), Eigen::Vector2d(6.3, 4.2)};
  const auto sides = grid_sides(6, 4);
  snap_to_domain_boundary(uv, domain, sides);
  for (int k = 0; k < 4; ++k) {
    CHECK(uv[sides[k].front()] == domain.corner(k));
    CHECK(uv[sides[k].back()] == domain.corner(k + 1));
    const Eigen::Vector2d dir = domain.corner(k + 1) - domain.corner(k);
    for (size_t i = 1; i < sides[k].size(); ++i) {
      const Eigen::Vector2d step = uv[sides[k][i]] - uv[sides[k][i - 1]];
      CHECK(step.dot(dir) > 0);                                 // strictly in order
      CHECK(std::abs(step.x() * dir.y() - step.y() * dir.x()) == 0.0);  // exactly on the side line
    }
  }
}

TEST_CASE("snap_to_circle: boundary on the circle in strict counter-clockwise order, the rest inside") {
  const Eigen::Vector2d centre(0.5, -0.25);
  const double radius = 1.1;
  std::vector<Eigen::Vector2d> uv;
  std::vector<int> loop;
  const int n = 40;
  for (int i = 0; i < n; ++i) {  // a loop shrunk inside the circle, as centroids sit half a cell in
    const double a = 2.0 * std::numbers::pi * i / n + 0.3;
    uv.push_back(centre + 0.9 * Eigen::Vector2d(std::cos(a), std::sin(a)));
    loop.push_back(i);
  }
  std::swap(uv[5], uv[6]);        // two vertices out of order
  uv.push_back(centre + Eigen::Vector2d(1.5, 0.2));  // an interior vertex outside the circle
  snap_to_circle(uv, loop, centre, radius);
  double previous = -1e9;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d d = uv[loop[i]] - centre;
    CHECK(d.norm() == doctest::Approx(radius).epsilon(1e-12));
    double a = std::atan2(d.y(), d.x());
    while (a <= previous) a += 2 * std::numbers::pi;
    if (i > 0) CHECK(a - previous < std::numbers::pi);  // the next one counter-clockwise, no jump round
    previous = a;
  }
  CHECK((uv.back() - centre).norm() <= radius * (1 + 1e-12));
}

TEST_CASE("untangle: a folded interior vertex is moved back and nothing stays inverted") {
  const TriMesh mesh = testing::grid_mesh(5, 5, 5.0, 5.0);
  auto uv = flat_uv(mesh);
  const int centre = 2 * 6 + 2;
  uv[centre] = Eigen::Vector2d(3.9, 3.8);  // far outside its one-ring: folds several triangles
  std::vector<char> boundary(mesh.num_vertices(), 0);
  for (const auto& side : grid_sides(5, 5))
    for (int v : side) boundary[v] = 1;
  const auto before = non_positive_faces(mesh.faces, uv).size();
  REQUIRE(before > 0);
  const UntangleResult r = untangle(mesh, boundary, uv);
  CHECK(r.inverted_before == static_cast<int>(before));
  CHECK(r.inverted_after == 0);
  CHECK(non_positive_faces(mesh.faces, uv).empty());
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (boundary[v]) CHECK(uv[v] == Eigen::Vector2d(mesh.positions[v].x(), mesh.positions[v].y()));
}
