#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

#include "core/common/errors.h"
#include "core/mesh/parameterization_check.h"
#include "core/pipeline/boundary_conform.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;

namespace {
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
  const auto sides = testing::grid_sides(6, 4);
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
  for (const auto& side : testing::grid_sides(5, 5))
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

TEST_CASE("untangle: a boundary vertex pushed past its neighbour slides back, corners stay") {
  // Grid 5 x 5 on [0, 5]^2; vertex (2, 0) of the bottom side is pushed past (3, 0): its faces fold
  // and no interior move can unfold them while it stays there.
  const TriMesh mesh = testing::grid_mesh(5, 5, 5.0, 5.0);
  std::vector<char> boundary(mesh.num_vertices(), 0), corner(mesh.num_vertices(), 0);
  for (const auto& side : testing::grid_sides(5, 5)) {
    for (int v : side) boundary[v] = 1;
    corner[side.front()] = corner[side.back()] = 1;
  }
  const int pushed = 2;
  auto folded = flat_uv(mesh);
  folded[pushed] = Eigen::Vector2d(3.4, 0.0);
  REQUIRE_FALSE(non_positive_faces(mesh.faces, folded).empty());

  auto held = folded;
  CHECK(untangle(mesh, boundary, held).inverted_after > 0);  // boundary vertices held: stuck

  int slides_asked = 0;
  const BoundarySlide along_side = [&](int v, const Eigen::Vector2d& p) -> std::optional<Eigen::Vector2d> {
    ++slides_asked;
    if (corner[v]) return std::nullopt;
    return p;  // a side vertex's neighbours lie on its side
  };
  auto slid = folded;
  const UntangleResult r = untangle(mesh, boundary, slid, 100, along_side);
  CHECK(slides_asked > 0);
  CHECK(r.inverted_after == 0);
  CHECK(non_positive_faces(mesh.faces, slid).empty());
  CHECK(slid[pushed].y() == 0.0);
  CHECK(slid[pushed].x() > 1.0);
  CHECK(slid[pushed].x() < 3.0);
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (corner[v]) CHECK(slid[v] == Eigen::Vector2d(mesh.positions[v].x(), mesh.positions[v].y()));
}

namespace {
std::vector<char> grid_boundary(const TriMesh& mesh, int nx, int ny) {
  std::vector<char> boundary(mesh.num_vertices(), 0);
  for (const auto& side : testing::grid_sides(nx, ny))
    for (int v : side) boundary[v] = 1;
  return boundary;
}
double min_signed_area(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv) {
  double lo = 1e300;
  for (const auto& f : mesh.faces) {
    const Eigen::Vector2d a = uv[f[1]] - uv[f[0]], b = uv[f[2]] - uv[f[0]];
    lo = std::min(lo, 0.5 * (a.x() * b.y() - a.y() * b.x()));
  }
  return lo;
}
}  // namespace

TEST_CASE("repair_stretch: an interior vertex pushed almost onto its ring's edge goes back, injective") {
  const TriMesh mesh = testing::grid_mesh(6, 6, 6.0, 6.0);
  auto uv = flat_uv(mesh);
  const auto boundary = grid_boundary(mesh, 6, 6);
  const std::vector<double> rho(mesh.num_vertices(), 1.0);
  const int v = 3 * 7 + 3;  // vertex (3, 3) at (3, 3)
  const Eigen::Vector2d home = uv[v];
  // Towards a neighbour edge until some triangle has ~1e-9 of its area: still positive, so the
  // untangle step leaves it, but the grid cell over it would span a whole cell of surface.
  const auto original = uv;
  uv[v] = Eigen::Vector2d(3.999999999, 3.5);
  REQUIRE(non_positive_faces(mesh.faces, uv).empty());
  REQUIRE(min_signed_area(mesh, uv) < 1e-8);
  const StretchRepairResult r = repair_stretch(mesh, boundary, rho, uv);
  CHECK(r.distorted_before > 0);
  CHECK(r.worst_before > 1e6);
  CHECK(r.distorted_after == 0);
  CHECK(r.worst_after < 2.0);
  CHECK(r.vertices_moved >= 1);
  CHECK(non_positive_faces(mesh.faces, uv).empty());
  CHECK((uv[v] - home).norm() < 0.2);  // from 1.1: the flat grid's own shape is the optimum
  for (int w = 0; w < mesh.num_vertices(); ++w)
    if (boundary[w]) CHECK(uv[w] == original[w]);
}

TEST_CASE("repair_stretch: a map already within the bound is left exactly as it is") {
  const TriMesh mesh = testing::grid_mesh(5, 4, 5.0, 4.0);
  auto uv = flat_uv(mesh);
  // A mild shear everywhere (distortion ~1.1): below the bound, so nothing moves.
  for (auto& p : uv) p.x() += 0.2 * p.y();
  const auto original = uv;
  const StretchRepairResult r =
      repair_stretch(mesh, grid_boundary(mesh, 5, 4), std::vector<double>(mesh.num_vertices(), 1.0), uv);
  CHECK(r.distorted_before == 0);
  CHECK(r.vertices_moved == 0);
  CHECK(uv == original);
}

TEST_CASE("repair_stretch: the target follows rho, so a denser half keeps its larger uv cells") {
  const TriMesh mesh = testing::grid_mesh(8, 4, 8.0, 4.0);
  const auto boundary = grid_boundary(mesh, 8, 4);
  // rho 3 on the right half: the right half's uv triangles are 3x the left's per surface area.
  std::vector<double> rho(mesh.num_vertices());
  auto uv = flat_uv(mesh);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    rho[v] = mesh.positions[v].x() > 4.0 ? 3.0 : 1.0;
    const double x = mesh.positions[v].x();
    uv[v].x() = x <= 4.0 ? x * 0.5 : 2.0 + (x - 4.0) * 1.5;  // left cells 1/2, right 3/2 wide
  }
  const int v = 2 * 9 + 6;  // an interior vertex of the right half, pushed onto its ring's edge
  const Eigen::Vector2d home = uv[v];
  uv[v] = Eigen::Vector2d(5.7, 2.999999);  // onto the ring edge from (7, 3) to (6, 3)
  REQUIRE(non_positive_faces(mesh.faces, uv).empty());
  const StretchRepairResult r = repair_stretch(mesh, boundary, rho, uv);
  CHECK(r.distorted_after == 0);
  CHECK(non_positive_faces(mesh.faces, uv).empty());
  CHECK((uv[v] - home).norm() < 0.2);  // from 1.2
}

TEST_CASE("repair_stretch: sizes that do not match the mesh are an InputError") {
  const TriMesh mesh = testing::grid_mesh(3, 3, 3.0, 3.0);
  auto uv = flat_uv(mesh);
  const std::vector<char> boundary(mesh.num_vertices(), 0);
  CHECK_THROWS_AS(repair_stretch(mesh, boundary, std::vector<double>(2, 1.0), uv), InputError);
  CHECK_THROWS_AS(repair_stretch(mesh, std::vector<char>(1, 0), std::vector<double>(mesh.num_vertices(), 1.0), uv),
                  InputError);
  StretchRepairOptions bad;
  bad.max_distortion = 0.5;
  CHECK_THROWS_AS(repair_stretch(mesh, boundary, std::vector<double>(mesh.num_vertices(), 1.0), uv, bad), InputError);
}

TEST_CASE("reembed_around_inverted: a tangle is re-solved within a few rings, the rest stays") {
  const TriMesh mesh = testing::grid_mesh(12, 12, 12.0, 12.0);
  const std::vector<char> boundary = grid_boundary(mesh, 12, 12);
  const std::vector<Eigen::Vector2d> flat = flat_uv(mesh);
  auto uv = flat;
  const int a = 4 * 13 + 4, b = 5 * 13 + 6;
  std::swap(uv[a], uv[b]);  // two interior vertices trade places: their rings fold
  REQUIRE_FALSE(non_positive_faces(mesh.faces, uv).empty());
  const ReembedResult r = reembed_around_inverted(mesh, boundary, uv);
  CHECK(r.inverted_after == 0);
  CHECK(non_positive_faces(mesh.faces, uv).empty());
  CHECK(r.rings >= 2);
  CHECK(r.vertices > 2);
  CHECK(r.vertices < 11 * 11);  // not the whole interior
  int moved = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    moved += uv[v] != (v == a ? flat[b] : v == b ? flat[a] : flat[v]);
    if (boundary[v]) CHECK(uv[v] == flat[v]);
  }
  CHECK(moved <= r.vertices);
  CHECK(uv[11 * 13 + 1] == flat[11 * 13 + 1]);  // far from the tangle
}

TEST_CASE("reembed_around_inverted: a cap on the vertices moved leaves uv as it was") {
  const TriMesh mesh = testing::grid_mesh(8, 8, 8.0, 8.0);
  const std::vector<char> boundary = grid_boundary(mesh, 8, 8);
  auto uv = flat_uv(mesh);
  std::swap(uv[3 * 9 + 3], uv[4 * 9 + 5]);
  const auto before = uv;
  const int inverted = static_cast<int>(non_positive_faces(mesh.faces, uv).size());
  REQUIRE(inverted > 0);
  const ReembedResult r = reembed_around_inverted(mesh, boundary, uv, {}, 1);
  CHECK(r.inverted_after == inverted);
  CHECK(r.vertices == 0);
  CHECK(uv == before);
}

TEST_CASE("spread_crowded_on_circle: nearly coincident boundary vertices are spread, the others stay") {
  const Eigen::Vector2d centre(0.25, 0.5);
  const double radius = 2.0;
  const int n = 40;
  std::vector<Eigen::Vector2d> uv;
  std::vector<int> loop;
  for (int i = 0; i < n; ++i) {
    // Vertices 10..14 crowd within 1e-13 rad after vertex 10, as a squeezed peninsula leaves them.
    const double a = i >= 10 && i <= 14 ? 2.0 * std::numbers::pi * 10 / n + 2e-14 * (i - 10)
                                        : 2.0 * std::numbers::pi * i / n;
    uv.push_back(centre + radius * Eigen::Vector2d(std::cos(a), std::sin(a)));
    loop.push_back(i);
  }
  const auto before = uv;
  spread_crowded_on_circle(uv, loop, centre, radius, 0.1);
  const double mean_gap = 2.0 * std::numbers::pi / n;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d p = uv[loop[i]] - centre, q = uv[loop[(i + 1) % n]] - centre;
    CHECK(p.norm() == doctest::Approx(radius).epsilon(1e-12));
    const double gap = std::remainder(std::atan2(q.y(), q.x()) - std::atan2(p.y(), p.x()), 2 * std::numbers::pi);
    CHECK(gap >= 0.1 * mean_gap * (1 - 1e-9));
  }
  for (int i : {0, 5, 8, 17, 25, 39}) CHECK((uv[i] - before[i]).norm() < 1e-12);
  const auto spread = uv;
  spread_crowded_on_circle(uv, loop, centre, radius, 0.1);  // nothing crowds any more: unchanged
  CHECK(uv == spread);
}
