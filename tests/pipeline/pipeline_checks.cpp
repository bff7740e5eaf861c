#include "tests/pipeline/pipeline_checks.h"

#include <doctest/doctest.h>

#include <algorithm>

#include "core/mesh/parameterization_check.h"
#include "tests/quad/ogrid_pullback_checks.h"
#include "tests/quad/quad_test_helpers.h"

namespace otquad::testing {

PipelineSpec bump_spec(const PolygonSoup& soup, double amplitude, int quads) {
  PipelineSpec spec;
  if (amplitude != 0) spec.density.bumps.push_back(nose_bump(soup, amplitude));
  spec.quads.target_count = quads;
  return spec;
}

void check_result(const PipelineResult& r, const PipelineSpec& spec, bool check_orientation) {
  CHECK(r.report.ot_converged);
  CHECK(r.report.ot_final_max_rel_error <= spec.solver.tolerance);
  CHECK(r.report.inverted_after_repair == 0);
  CHECK(non_positive_faces(r.mesh.faces, r.uv).empty());
  CHECK(r.report.num_quads == r.report.nx * r.report.ny);
  const GridCase grid{r.mesh, r.uv, r.report.domain, r.sides};
  check_structured(grid, r.quads, check_orientation);
}

QuadQuality check_ogrid_result(const PipelineResult& r, const PipelineSpec& spec, double min_agreeing) {
  CHECK(r.report.ot_converged);
  CHECK(r.report.ot_final_max_rel_error <= spec.solver.tolerance);
  CHECK(r.report.inverted_after_repair == 0);
  REQUIRE(r.ogrid.has_value());
  return check_ogrid_pullback(r.mesh, r.uv, r.boundary, *r.ogrid, r.quads, r.disk_radius, min_agreeing, true);
}

std::vector<int> bad_quads_off_corners(const PipelineResult& r) {
  const int nx = r.quads.nx, ny = r.quads.ny;
  const std::vector<int> corners{0, nx - 1, (ny - 1) * nx, ny * nx - 1};
  std::vector<int> bad;
  for (int k = 0; k < static_cast<int>(r.quads.quads.size()); ++k) {
    if (std::find(corners.begin(), corners.end(), k) != corners.end()) continue;
    QuadMesh one;
    for (int c = 0; c < 4; ++c) one.nodes.push_back(r.quads.nodes[r.quads.quads[k][c]]);
    one.quads.push_back({0, 1, 2, 3});
    if (measure_quad_quality(one).scaled_jacobian.min <= 0) bad.push_back(k);
  }
  return bad;
}

}  // namespace otquad::testing
