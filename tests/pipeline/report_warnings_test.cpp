#include <doctest/doctest.h>

#include <string>

#include "core/pipeline/report_warnings.h"

using namespace otquad;

namespace {

// A report with nothing to warn about: valid quads, density on its promise, a converged map.
PipelineReport clean_report() {
  PipelineReport r;
  r.num_quads = 400;
  r.rho_min = 1;
  r.rho_max = 9;
  r.density_fidelity = {.slope = -0.99, .intercept = 0, .r_squared = 0.97, .quads = 400};
  r.conformal.path = "cetm-newton";
  QuadDefect worst;
  worst.quad = 17;
  worst.shape.scaled_jacobian = 0.62;
  worst.shape.min_angle_deg = 48;
  worst.shape.max_angle_deg = 131;
  worst.centre = {1.5, -2.0, 0.25};
  r.quality.worst = {worst};
  return r;
}

bool mentions(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

}  // namespace

TEST_CASE("report_warnings: a clean report has none") { CHECK(report_warnings(clean_report()).empty()); }

TEST_CASE("report_warnings: folded quads are counted and the worst one is located") {
  PipelineReport r = clean_report();
  r.quality.non_positive_jacobian = 3;
  r.quality.failing_any_gate = 12;
  r.quality.worst.front().shape.scaled_jacobian = -0.221;
  const auto w = report_warnings(r);
  REQUIRE(w.size() == 1);
  CHECK(mentions(w[0], "3 of 400 quads are folded"));
  CHECK(mentions(w[0], "quad 17 at (1.5, -2, 0.25)"));
  CHECK(mentions(w[0], "scaled Jacobian -0.221"));
  CHECK_FALSE(mentions(w[0], "gates"));  // the fold is what matters; the gate count would repeat it
}

TEST_CASE("report_warnings: quads outside the quality gates, none folded") {
  PipelineReport r = clean_report();
  r.quality.failing_any_gate = 5;
  const auto w = report_warnings(r);
  REQUIRE(w.size() == 1);
  CHECK(mentions(w[0], "5 of 400 quads miss the element-quality gates"));
  CHECK(mentions(w[0], "corner angles 48-131 deg"));
}

TEST_CASE("report_warnings: the density promise, only where rho varies") {
  PipelineReport r = clean_report();
  r.density_fidelity.r_squared = 0.789;
  auto w = report_warnings(r);
  REQUIRE(w.size() == 1);
  CHECK(mentions(w[0], "R^2 0.789"));

  r.density_fidelity = {.slope = -1.15, .intercept = 0, .r_squared = 0.95, .quads = 400};
  w = report_warnings(r);
  REQUIRE(w.size() == 1);
  CHECK(mentions(w[0], "slope -1.150"));

  // Uniform rho: the regression has nothing to fit (slope and R^2 read 0), which is no failure.
  r.rho_max = r.rho_min;
  r.density_fidelity = {};
  CHECK(report_warnings(r).empty());
}

TEST_CASE("report_warnings: a fallback or trimmed conformal map, of the layout that ran") {
  PipelineReport r = clean_report();
  r.conformal.path = "harmonic+floater";
  r.conformal.fallback_reason = "Newton: 8 triangle(s) degenerate in the flat metric";
  auto w = report_warnings(r);
  REQUIRE(w.size() == 1);
  CHECK(mentions(w[0], "path harmonic+floater"));
  CHECK(mentions(w[0], "8 triangle(s) degenerate"));

  // The O-grid's map is the disk map; the rectangle's report is then unused.
  r.disk_conformal = DiskMapReport{};
  r.disk_conformal->path = "cetm-newton";
  CHECK(report_warnings(r).empty());
  r.disk_conformal->fallback_reason = "the disk map trimmed 12 triangle(s)";
  w = report_warnings(r);
  REQUIRE(w.size() == 1);
  CHECK(mentions(w[0], "trimmed 12"));
}

TEST_CASE("report_warnings: triangles left inverted") {
  PipelineReport r = clean_report();
  r.inverted_after_repair = 2;
  const auto w = report_warnings(r);
  REQUIRE(w.size() == 1);
  CHECK(mentions(w[0], "2 triangle(s)"));
}

TEST_CASE("report_warnings: vertices re-embedded instead of placed by OT") {
  PipelineReport r = clean_report();
  r.reembedded_vertices = 87;
  r.reembed_rings = 2;
  const auto w = report_warnings(r);
  REQUIRE(w.size() == 1);
  CHECK(mentions(w[0], "87 vertices within 2 rings"));
}
