#include <doctest/doctest.h>

#include <map>

#include "tests/support/procedural_meshes.h"

namespace {
// chi = V - E + F and the number of boundary edges, counted directly.
std::pair<int, int> euler_and_boundary(const otquad::TriMesh& m) {
  std::map<std::pair<int, int>, int> uses;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      int a = f[k], b = f[(k + 1) % 3];
      uses[{std::min(a, b), std::max(a, b)}]++;
    }
  int boundary = 0;
  for (const auto& [e, n] : uses) boundary += (n == 1);
  return {m.num_vertices() - int(uses.size()) + m.num_faces(), boundary};
}
double signed_area(const otquad::TriMesh& m, const std::array<int, 3>& f) {
  const auto &a = m.positions[f[0]], &b = m.positions[f[1]], &c = m.positions[f[2]];
  return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}
}  // namespace

TEST_CASE("procedural meshes: grid and disk are counter-clockwise topological disks") {
  for (const auto& m : {otquad::testing::grid_mesh(5, 3, 2.0, 1.0), otquad::testing::disk_mesh(4)}) {
    const auto [chi, boundary] = euler_and_boundary(m);
    CHECK(chi == 1);
    CHECK(boundary > 0);
    for (const auto& f : m.faces) CHECK(signed_area(m, f) > 0);
  }
  CHECK(otquad::testing::disk_mesh(4).num_vertices() == 1 + 3 * 4 * 5);
  CHECK(otquad::testing::disk_mesh(4).num_faces() == 6 * 16);
}
