#include <doctest/doctest.h>

#include "core/common/errors.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"
#include "core/pipeline/layout_choice.h"
#include "tests/support/procedural_meshes.h"
#include "tests/support/test_data.h"

using namespace otquad;

TEST_CASE("choose_layout auto: a square sheet has four clear corners, a face scan and a round disk have none") {
  PipelineSpec spec;
  spec.layout = Layout::automatic;
  const LayoutChoice sheet = choose_layout(testing::grid_mesh(20, 12, 2.0, 1.2), spec);
  CHECK(sheet.layout == Layout::rectangle);
  CHECK(sheet.reason.find("four clear corners") != std::string::npos);

  const LayoutChoice round = choose_layout(testing::disk_mesh(12), spec);
  CHECK(round.layout == Layout::ogrid);

  const TriMesh face = to_tri_mesh(read_polygon_soup(testing::bundled_data_dir() + "/human_face_5k.obj"));
  const LayoutChoice scan = choose_layout(face, spec);
  CHECK(scan.layout == Layout::ogrid);
  CHECK(scan.reason.find("no four clear corners") != std::string::npos);

  spec.corners = std::array<int, 4>{0, 1, 2, 3};
  CHECK(choose_layout(face, spec).layout == Layout::rectangle);
  spec.corners.reset();
  spec.quads.resolution = std::array<int, 2>{10, 10};
  CHECK(choose_layout(face, spec).layout == Layout::rectangle);
}

TEST_CASE("choose_layout: an explicit layout is kept; the O-grid refuses corners and a resolution") {
  const TriMesh sheet = testing::grid_mesh(8, 8, 1.0, 1.0);
  PipelineSpec spec;
  spec.layout = Layout::ogrid;
  CHECK(choose_layout(sheet, spec).layout == Layout::ogrid);
  spec.layout = Layout::rectangle;
  CHECK(choose_layout(testing::disk_mesh(6), spec).layout == Layout::rectangle);
  spec.layout = Layout::ogrid;
  spec.quads.resolution = std::array<int, 2>{4, 4};
  CHECK_THROWS_AS(choose_layout(sheet, spec), InputError);
}
