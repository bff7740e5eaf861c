// End-to-end runs of the pipeline on the bundled sample (always available).
#include <doctest/doctest.h>

#include <cmath>

#include "core/mesh/mesh_io.h"
#include "core/pipeline/pipeline.h"
#include "tests/pipeline/pipeline_checks.h"
#include "tests/quad/ogrid_pullback_checks.h"
#include "tests/support/test_data.h"

using namespace otquad;

namespace {
PolygonSoup bundled_face() { return read_polygon_soup(testing::bundled_data_dir() + "/human_face_5k.obj"); }
}  // namespace

TEST_CASE("pipeline: bundled sample, uniform density: structured valid quads, areas evened out") {
  const PolygonSoup soup = bundled_face();
  const PipelineSpec spec = testing::bump_spec(soup, 0.0, 800);
  const PipelineResult r = run_pipeline(soup, spec);
  testing::check_result(r, spec, true);
  CHECK(testing::bad_quads_off_corners(r).empty());
  // After OT each triangle holds its share of the domain far more evenly than the conformal map.
  CHECK(r.report.area_fidelity.after_ot.std < 0.5 * r.report.area_fidelity.conformal.std);
  CHECK(r.report.placement == "brenier");
}

TEST_CASE("pipeline: bundled sample, a 4:1 nose bump: quad area follows 1/rho") {
  const PolygonSoup soup = bundled_face();
  const PipelineSpec spec = testing::bump_spec(soup, 3.0, 1500);
  const PipelineResult r = run_pipeline(soup, spec);
  testing::check_result(r, spec, true);
  CHECK(testing::bad_quads_off_corners(r).empty());
  CHECK(r.report.density_fidelity.slope == doctest::Approx(-1.0).epsilon(0.1));
  CHECK(r.report.density_fidelity.r_squared >= 0.9);
}

TEST_CASE("pipeline: O-grid layout on the bundled sample, uniform and with a 4:1 bump") {
  const PolygonSoup soup = bundled_face();
  for (const double amplitude : {0.0, 3.0}) {
    CAPTURE(amplitude);
    PipelineSpec spec = testing::bump_spec(soup, amplitude, 1200);
    spec.layout = Layout::ogrid;
    const PipelineResult r = run_pipeline(soup, spec);
    CHECK(r.report.layout == "ogrid");
    CHECK(r.report.disk_conformal.has_value());
    const QuadQuality q = testing::check_ogrid_result(r, spec, 1.0);
    CHECK(q.non_positive_jacobian == 0);
    CHECK(q.scaled_jacobian.min >= 0.3);  // no boundary corner: measured 0.67 at 4000 quads, uniform
    if (amplitude > 0) {
      CHECK(r.report.density_fidelity.slope == doctest::Approx(-1.0).epsilon(0.1));
      CHECK(r.report.density_fidelity.r_squared >= 0.9);
    }
  }
}

TEST_CASE("pipeline: the O-grid's turn is one of those tried, and the kept template is the turned one") {
  // The bundled sample with a 9:1 bump at 4000 quads: the unturned template left 14 quads outside
  // the gates (angles to 153 degrees), the turns of 15-45 degrees none (session 9).
  const PolygonSoup soup = bundled_face();
  PipelineSpec spec = testing::bump_spec(soup, 8.0, 4000);
  spec.layout = Layout::ogrid;
  const PipelineResult r = run_pipeline(soup, spec);
  REQUIRE(r.ogrid.has_value());
  const double deg = r.report.ogrid_rotation_deg;
  CHECK(deg >= 0);
  CHECK(deg < 90);
  CHECK(std::abs(std::remainder(deg, 15.0)) < 1e-9);
  CHECK(r.ogrid->rotation * 180 / M_PI == doctest::Approx(deg));
  CHECK(deg > 0);
  const QuadQuality q = testing::check_ogrid_result(r, spec, 1.0);
  CHECK(q.failing_any_gate == 0);
  CHECK(r.report.density_fidelity.slope == doctest::Approx(-1.0).epsilon(0.1));
  CHECK(r.report.density_fidelity.r_squared >= 0.9);
}

TEST_CASE("pipeline: the quality post-pass is reported, and off leaves the template's parameters") {
  const PolygonSoup soup = bundled_face();
  PipelineSpec spec = testing::bump_spec(soup, 3.0, 600);
  spec.layout = Layout::ogrid;
  const PipelineResult on = run_pipeline(soup, spec);
  REQUIRE(on.report.smoothing.has_value());
  CHECK(on.report.smoothing->after.failing_any <= on.report.smoothing->before.failing_any);
  CHECK(on.report.smoothing->max_area_change <= 0.25 + 1e-12);
  spec.quads.smoothing = false;
  const PipelineResult off = run_pipeline(soup, spec);
  CHECK_FALSE(off.report.smoothing.has_value());
  testing::check_ogrid_pullback(off.mesh, off.uv, off.boundary, *off.ogrid, off.quads, off.disk_radius);
}

// The rectangle's corner quads on this smooth boundary are outside the gates, so the pass moves
// nodes there; the spec's bound must reach it (no quad stays folded, so the wider last attempt
// for folds does not run).
TEST_CASE("pipeline: quads.max_area_change bounds the quality post-pass") {
  const PolygonSoup soup = bundled_face();
  PipelineSpec spec = testing::bump_spec(soup, 3.0, 600);
  const PipelineResult wide = run_pipeline(soup, spec);
  spec.quads.max_area_change = 0.02;
  const PipelineResult tight = run_pipeline(soup, spec);
  REQUIRE(wide.report.smoothing.has_value());
  REQUIRE(tight.report.smoothing.has_value());
  MESSAGE("largest area change: bound 0.25 " << wide.report.smoothing->max_area_change << ", bound 0.02 "
                                             << tight.report.smoothing->max_area_change);
  CHECK(wide.report.smoothing->max_area_change > 0.02);
  CHECK(tight.report.quality.non_positive_jacobian == 0);
  CHECK(tight.report.smoothing->max_area_change <= 0.02 + 1e-12);
}

TEST_CASE("pipeline: centroid placement (the paper's) also gives a valid result") {
  const PolygonSoup soup = bundled_face();
  PipelineSpec spec = testing::bump_spec(soup, 3.0, 800);
  spec.placement = VertexPlacement::centroid;
  const PipelineResult r = run_pipeline(soup, spec);
  testing::check_result(r, spec, true);
  CHECK(r.report.placement == "centroid");
  CHECK(r.report.density_fidelity.slope == doctest::Approx(-1.0).epsilon(0.15));
}

TEST_CASE("pipeline: explicit resolution and snapshots every 2 Newton iterations") {
  const PolygonSoup soup = bundled_face();
  PipelineSpec spec = testing::bump_spec(soup, 3.0, 0);
  spec.quads.resolution = std::array<int, 2>{20, 15};
  std::vector<int> iterations;
  SnapshotRequest snapshots{2, [&](int it, const QuadMesh& q) {
                              iterations.push_back(it);
                              CHECK(q.quads.size() == 300u);
                            }};
  const PipelineResult r = run_pipeline(soup, spec, {}, {}, snapshots);
  CHECK(r.report.nx == 20);
  CHECK(r.report.ny == 15);
  REQUIRE_FALSE(iterations.empty());
  for (int it : iterations) CHECK(it % 2 == 0);
  CHECK(static_cast<int>(iterations.size()) == r.report.ot_iterations / 2);
}

TEST_CASE("pipeline: progress reaches every stage and cancellation stops the run") {
  const PolygonSoup soup = bundled_face();
  std::vector<std::string> stages;
  std::stop_source stop;
  // Cancel as soon as OT reports its first iteration: the run must end with Cancelled.
  const ProgressSink sink = [&](const ProgressEvent& e) {
    if (stages.empty() || stages.back() != e.stage) stages.push_back(e.stage);
    if (e.stage == "ot" && e.iteration >= 1) stop.request_stop();
  };
  CHECK_THROWS_AS(run_pipeline(soup, PipelineSpec{}, sink, stop.get_token()), Cancelled);
  CHECK(std::find(stages.begin(), stages.end(), "conformal") != stages.end());
  CHECK(std::find(stages.begin(), stages.end(), "ot") != stages.end());
}

TEST_CASE("pipeline: a spec that does not fit the mesh is refused with its pointer") {
  const PolygonSoup soup = bundled_face();
  PipelineSpec spec;
  spec.density.bumps.push_back({std::nullopt, soup.num_vertices(), 1.0, 1.0});
  try {
    run_pipeline(soup, spec);
    FAIL("expected InputError");
  } catch (const InputError& e) {
    CHECK(e.code() == "invalid-spec");
    CHECK(std::string(e.what()).find("/density/bumps/0/vertex") != std::string::npos);
  }
}

TEST_CASE("pipeline: an invalid mesh is refused with its rule codes") {
  PolygonSoup soup = bundled_face();
  soup.positions[10].x() = std::nan("");
  try {
    run_pipeline(soup, PipelineSpec{});
    FAIL("expected InputError");
  } catch (const InputError& e) {
    CHECK(e.code() == "invalid-mesh");
    CHECK(std::string(e.what()).find("nan-coordinate") != std::string::npos);
  }
}
