// Trimming the parts of a disk narrower than a width (core/mesh/narrow_parts.h).
#include <doctest/doctest.h>

#include <algorithm>

#include "core/mesh/narrow_parts.h"
#include "core/mesh/topology.h"
#include "core/mesh/validate.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;

TEST_CASE("narrow parts: a peninsula narrower than the width goes, the square it stands on stays whole") {
  // 12 x 12 squares of side 1/12 with a strip 2 squares wide (1/6) and 24 long on top.
  const TriMesh mesh = to_tri_mesh(testing::grid_with_peninsula(12, 2, 24));
  const std::optional<BoundaryTrim> trim = trim_narrow_parts(mesh, 0.25);
  REQUIRE(trim.has_value());
  // The strip's 96 triangles go but for those its base's balls still reach (at most its first
  // two rows of squares); the square keeps all its vertices but those within a width of its
  // corners, which the balls (of path distances, on a grid 3 edges to the width) do not reach.
  CHECK(trim->faces_removed >= 96 - 8);
  CHECK(trim->faces_removed <= 96 + 4 * 8);
  CHECK(trim->mesh.num_faces() + trim->faces_removed == mesh.num_faces());
  std::vector<char> square_vertex_kept(13 * 13, 0);
  for (int v : trim->old_vertex)
    if (v < 13 * 13) square_vertex_kept[v] = 1;
  for (int v = 0; v < 13 * 13; ++v) {
    const Eigen::Vector3d& p = mesh.positions[v];
    CAPTURE(v);
    if (std::min(p.x(), 1 - p.x()) > 0.25 || std::min(p.y(), 1 - p.y()) > 0.25) CHECK(square_vertex_kept[v]);
  }
  for (int v = 0; v < trim->mesh.num_vertices(); ++v) {
    CHECK(trim->mesh.positions[v] == mesh.positions[trim->old_vertex[v]]);
    CHECK(trim->mesh.positions[v].y() <= 1 + 2.0 / 12 + 1e-12);
  }
  CHECK(trim->area_fraction == doctest::Approx(trim->faces_removed / 2.0 / 12 / 12 / (1 + 48.0 / 144)).epsilon(0.1));
  CHECK(validate_mesh(to_polygon_soup(trim->mesh)).is_valid_disk());
}

TEST_CASE("narrow parts: a square loses at most its corners' tips, a strip narrower than the width everything") {
  const TriMesh square = testing::grid_mesh(12, 12, 1.0, 1.0);
  const std::optional<BoundaryTrim> rounded = trim_narrow_parts(square, 0.25);
  REQUIRE(rounded.has_value());
  CHECK(rounded->faces_removed <= 4 * 8);
  for (int v = 0; v < rounded->mesh.num_vertices(); ++v) CHECK(rounded->old_vertex[v] >= 0);
  CHECK(validate_mesh(to_polygon_soup(rounded->mesh)).is_valid_disk());
  // The strip itself (1/6 wide) is narrower than 0.25 everywhere: no centre, nothing left to keep.
  const TriMesh strip = testing::grid_mesh(2, 24, 2.0 / 12, 2.0);
  CHECK_FALSE(trim_narrow_parts(strip, 0.25).has_value());
}
