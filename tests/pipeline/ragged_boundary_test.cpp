// Scans with ragged boundaries: a narrow peninsula, which a conformal map squeezes exponentially
// in its length over its width, must still mesh.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/mesh/boundary_ears.h"
#include "core/mesh/topology.h"
#include "core/mesh/validate.h"
#include "core/pipeline/pipeline.h"
#include "tests/pipeline/pipeline_checks.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;
using otquad::testing::grid_with_peninsula;

namespace {

// The square's corners, so the peninsula stands on one side of the rectangle (automatic corners
// put one on its tip, and the map does not squeeze).
PipelineSpec rectangle_spec(int n, double amplitude) {
  PipelineSpec spec;
  spec.layout = Layout::rectangle;
  spec.corners = std::array<int, 4>{0, n, (n + 1) * (n + 1) - 1, n * (n + 1)};
  spec.quads.target_count = 400;
  if (amplitude > 0) spec.density.bumps.push_back({Eigen::Vector3d(0.5, 0.5, 0), std::nullopt, 0.15, amplitude});
  return spec;
}

}  // namespace

TEST_CASE("ragged boundary: the test meshes are disks with a long, narrow peninsula") {
  const PolygonSoup soup = grid_with_peninsula(12, 1, 14);
  CHECK(soup.num_faces() == 2 * (12 * 12 + 14));
  CHECK(boundary_loop(to_tri_mesh(soup)).size() == 4 * 12 + 2 * 14);
  CHECK(grid_with_peninsula(12, 2, 24).num_faces() == 2 * (12 * 12 + 2 * 24));
}

TEST_CASE("ragged boundary: a strip one triangle wide the map squeezes below precision is trimmed, and the rest meshes") {
  const PolygonSoup soup = grid_with_peninsula(12, 1, 14);
  for (const double amplitude : {0.0, 8.0}) {
    CAPTURE(amplitude);
    const PipelineSpec spec = rectangle_spec(12, amplitude);
    const PipelineResult r = run_pipeline(soup, spec);
    const std::string& reason = r.report.conformal.fallback_reason;
    CAPTURE(reason);
    CHECK(reason.find("28 triangle(s) in strips one triangle wide") != std::string::npos);
    CHECK(r.report.conformal.path == "cetm-newton");  // the square that remains maps conformally
    for (const auto& p : r.mesh.positions) CHECK(p.y() <= 1 + 1e-12);
    testing::check_result(r, spec, true);
    CHECK(r.report.quality.non_positive_jacobian == 0);
    if (amplitude > 0) {
      CHECK(r.report.density_fidelity.slope == doctest::Approx(-1.0).epsilon(0.1));
      CHECK(r.report.density_fidelity.r_squared >= 0.9);
    }
  }
}

TEST_CASE("ragged boundary: a wider peninsula that still squeezes gets the arc-length Floater map") {
  const PolygonSoup soup = grid_with_peninsula(12, 2, 24);
  for (const double amplitude : {0.0, 8.0}) {
    CAPTURE(amplitude);
    const PipelineSpec spec = rectangle_spec(12, amplitude);
    const PipelineResult r = run_pipeline(soup, spec);
    CAPTURE(r.report.conformal.fallback_reason);
    CHECK(r.report.conformal.path == "floater-arclength");
    CHECK(r.report.conformal.fallback_reason.find("squeezes the surface near") != std::string::npos);
    // The grid cannot follow the peninsula's boundary without a few degenerate quads there (so
    // no orientation check), but the rest must be valid. "A few": 4-5 of ~400 quads, moving with
    // the OT's rounding; 2 % holds that without pinning one build's count.
    testing::check_result(r, spec, false);
    CHECK(r.report.quality.non_positive_jacobian <= static_cast<long>(r.quads.quads.size()) / 50);
    if (amplitude > 0) CHECK(r.report.density_fidelity.slope == doctest::Approx(-1.0).epsilon(0.1));
  }
}

TEST_CASE("ragged boundary: trimming ears peels a strip one triangle wide, keeps what is asked, leaves a disk") {
  const TriMesh mesh = to_tri_mesh(grid_with_peninsula(12, 1, 14));
  // Two of the square's corners are ears too (their square's diagonal misses them).
  CHECK(trim_boundary_ears(mesh).faces_removed == 30);
  const std::vector<int> corners{0, 12, 13 * 13 - 1, 12 * 13};
  const BoundaryTrim trim = trim_boundary_ears(mesh, corners);
  CHECK(trim.faces_removed == 28);
  CHECK(trim.mesh.num_faces() == 288);
  CHECK(trim.mesh.num_vertices() == 13 * 13);
  CHECK(trim.area_fraction == doctest::Approx(28.0 / (288 + 28)).epsilon(0.05));
  CHECK(boundary_loop(trim.mesh).size() == 4 * 12);
  for (int v = 0; v < trim.mesh.num_vertices(); ++v) CHECK(trim.mesh.positions[v] == mesh.positions[trim.old_vertex[v]]);
  // Keeping the tip's corner keeps the strip: its other tip vertex then has two triangles.
  const int tip = mesh.num_vertices() - 2;  // the tip's left vertex, the ear (its right has two)
  std::vector<int> keep = corners;
  keep.push_back(tip);
  CHECK(trim_boundary_ears(mesh, keep).faces_removed == 0);
  // A mesh without ears is returned as it is.
  const BoundaryTrim none = trim_boundary_ears(trim.mesh, corners);
  CHECK(none.faces_removed == 0);
  CHECK(none.mesh.faces == trim.mesh.faces);
}

// A peninsula 2 squares wide (1/6) and 60 long: the rectangle map and its fallbacks lay its
// triangles flat, so the whole mesh fails; at 40 quads (each ~0.21 across) the peninsula is
// narrower than a quad, so it is trimmed and the square meshes, which the report and a warning say.
TEST_CASE("ragged boundary: where the whole mesh fails, the parts narrower than a quad are trimmed and the rest meshes") {
  const PolygonSoup soup = grid_with_peninsula(12, 2, 60);
  PipelineSpec spec;
  spec.quads.target_count = 40;
  std::vector<std::string> stages;
  const PipelineResult r = run_pipeline(soup, spec, [&](const ProgressEvent& p) { stages.push_back(p.stage); });
  REQUIRE(r.report.narrow_trim.has_value());
  // The stages start over after "trim", so a watcher sees why.
  const auto trim = std::find(stages.begin(), stages.end(), "trim");
  REQUIRE(trim != stages.end());
  CHECK(std::find(trim, stages.end(), "conformal") != stages.end());
  MESSAGE("trimmed " << r.report.narrow_trim->faces << " faces; whole mesh: " << r.report.narrow_trim->failure);
  CHECK(r.report.narrow_trim->faces >= 200);
  CHECK(r.report.narrow_trim->width == doctest::Approx(std::sqrt((1 + 2.0 * 60 / 144) / 40)).epsilon(0.05));
  for (const auto& p : r.mesh.positions) CHECK(p.y() <= 1 + 3.0 / 12);
  CHECK(r.report.quality.non_positive_jacobian == 0);
  bool warned = false;
  for (const auto& w : r.report.warnings) warned = warned || w.find("narrower than") != std::string::npos;
  CHECK(warned);
}
