// Trimming the parts of a disk narrower than a width (core/mesh/narrow_parts.h).
#include <doctest/doctest.h>

#include <algorithm>

#include "core/mesh/narrow_parts.h"
#include "core/mesh/topology.h"
#include "core/mesh/validate.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;

namespace {

// Vertices of the unit square [0, 1]^2 at least `depth` from its sides (up to rounding).
bool inside_square(const Eigen::Vector3d& p, double depth) {
  return std::min({p.x(), 1 - p.x(), p.y(), 1 - p.y()}) >= depth - 1e-12 && p.y() <= 1 + 1e-12;
}

}  // namespace

TEST_CASE("narrow parts: a peninsula narrower than the width goes, the square it stands on loses one ring") {
  // 12 x 12 squares of side 1/12 with a strip 2 squares wide (1/6) and 24 long on top. At width
  // 0.25 the centres are the vertices 2 edges or more inside; what lies within 0.125 of them is
  // the square but its boundary ring (and the two inner corners whose diagonal points away), and
  // none of the strip.
  const TriMesh mesh = to_tri_mesh(testing::grid_with_peninsula(12, 2, 24));
  const std::optional<BoundaryTrim> trim = trim_narrow_parts(mesh, 0.25);
  REQUIRE(trim.has_value());
  CHECK(trim->mesh.num_faces() >= 2 * 10 * 10 - 4);
  CHECK(trim->mesh.num_faces() <= 2 * 10 * 10);
  CHECK(trim->faces_removed == mesh.num_faces() - trim->mesh.num_faces());
  std::vector<char> kept(mesh.num_vertices(), 0);
  for (int v = 0; v < trim->mesh.num_vertices(); ++v) {
    CHECK(trim->mesh.positions[v] == mesh.positions[trim->old_vertex[v]]);
    CHECK(inside_square(trim->mesh.positions[v], 1.0 / 12));
    kept[trim->old_vertex[v]] = 1;
  }
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (inside_square(mesh.positions[v], 2.0 / 12)) CHECK(kept[v]);
  CHECK(trim->area_fraction == doctest::Approx(1 - trim->mesh.num_faces() / 2.0 / (144 + 48)).epsilon(0.02));
  CHECK(validate_mesh(to_polygon_soup(trim->mesh)).is_valid_disk());
}

TEST_CASE("narrow parts: a narrow width takes the boundary ring only; a strip narrower than the width goes whole") {
  const TriMesh square = testing::grid_mesh(12, 12, 1.0, 1.0);
  // Half of 0.01 is below an edge (1/12): every interior vertex is a centre, and only the boundary
  // vertices are out of reach, so the ring of faces along the boundary goes.
  const std::optional<BoundaryTrim> ring = trim_narrow_parts(square, 0.01);
  REQUIRE(ring.has_value());
  CHECK(ring->faces_removed == 2 * (4 * 12 - 4));
  for (const auto& p : ring->mesh.positions) CHECK(inside_square(p, 1.0 / 12));
  // The strip (1/6 wide) is narrower than 0.25 everywhere: no centre, nothing left to keep.
  const TriMesh strip = testing::grid_mesh(2, 24, 2.0 / 12, 2.0);
  CHECK_FALSE(trim_narrow_parts(strip, 0.25).has_value());
}
