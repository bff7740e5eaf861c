// The OT resolution (solver.ot_points): the automatic choice, the coarse solve's transport map
// against the full solve's, and coarse runs of the whole pipeline on the bundled sample.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/common/errors.h"
#include "core/mesh/mesh_io.h"
#include "core/ot/ot_multilevel.h"
#include "core/pipeline/brenier_positions.h"
#include "core/pipeline/ot_resolution.h"
#include "core/pipeline/pipeline.h"
#include "tests/pipeline/pipeline_checks.h"
#include "tests/support/test_data.h"

using namespace otquad;

namespace {

PolygonSoup bundled_face() { return read_polygon_soup(testing::bundled_data_dir() + "/human_face_5k.obj"); }

// A jittered g x g grid on [0.05, 0.95]^2, triangulated, with masses from a smooth density that
// varies 4:1 (the masses of a conformal map's vertices under a bump).
struct GridProblem {
  OtProblem problem;
  TriMesh mesh;
};

GridProblem grid_problem(int g) {
  GridProblem out;
  out.problem.domain = ConvexDomain(Box2{Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones()});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.2, 0.2);
  const double h = 0.9 / (g - 1);
  for (int j = 0; j < g; ++j)
    for (int i = 0; i < g; ++i) {
      const bool inner = i > 0 && j > 0 && i < g - 1 && j < g - 1;
      const Eigen::Vector2d y(0.05 + h * (i + (inner ? jitter(rng) : 0)), 0.05 + h * (j + (inner ? jitter(rng) : 0)));
      out.problem.points.push_back(y);
      out.problem.masses.push_back(1.0 + 3.0 * std::exp(-(y - Eigen::Vector2d(0.6, 0.4)).squaredNorm() / 0.02));
      out.mesh.positions.push_back(Eigen::Vector3d(y.x(), y.y(), 0));
    }
  for (int j = 0; j + 1 < g; ++j)
    for (int i = 0; i + 1 < g; ++i) {
      const int a = j * g + i;
      out.mesh.faces.push_back({a, a + 1, a + g + 1});
      out.mesh.faces.push_back({a, a + g + 1, a + g});
    }
  return out;
}

}  // namespace

TEST_CASE("ot_points_to_solve: all, a count, or automatic (the default) by mesh and quad count") {
  const OtPoints automatic, all{OtPoints::Mode::all, 0}, count{OtPoints::Mode::count, 20000};
  CHECK(automatic.mode == OtPoints::Mode::automatic);
  CHECK(ot_points_to_solve(all, 200000, 4000, true) == 200000);
  CHECK(ot_points_to_solve(count, 200000, 4000, true) == 20000);
  CHECK(ot_points_to_solve(count, 5000, 4000, true) == 5000);
  CHECK(ot_points_to_solve(count, 30000, 4000, true) == 30000);  // 20000 > 30000 / 2: not worth it
  CHECK(ot_points_to_solve(count, 5000, 4000, false) == 5000);  // not coarse: centroids are fine
  CHECK_THROWS_AS(ot_points_to_solve(count, 200000, 4000, false), InputError);
  CHECK_THROWS_AS(ot_points_to_solve({OtPoints::Mode::count, 0}, 200000, 4000, true), InputError);
  // Small meshes are solved in full, large ones at a multiple of the quad count.
  CHECK(ot_points_to_solve(automatic, 20000, 4000, true) == 20000);
  CHECK(ot_points_to_solve(automatic, 220000, 4000, true) == 32000);
  CHECK(ot_points_to_solve(automatic, 103000, 2000, true) == 30000);
  CHECK(ot_points_to_solve(automatic, 56000, 4000, true) == 56000);  // 32000 > 56000 / 2
  CHECK(ot_points_to_solve(automatic, 220000, 100000, true) == 220000);  // many quads: no coarsening
  CHECK(ot_points_to_solve(automatic, 220000, 4000, false) == 220000);   // centroids need all cells
}

TEST_CASE("solve_coarse_ot: the Brenier positions follow the full solve's within a fraction of the coarse spacing") {
  const GridProblem g = grid_problem(90);  // 8100 points
  OtOptions options;
  const OtResult full = solve_semi_discrete_ot(g.problem, options);
  REQUIRE(full.converged);
  const CoarseOtResult coarse = solve_coarse_ot(g.problem, 1000, options);
  REQUIRE(coarse.coarse.converged);
  CHECK(coarse.picked.size() == 1012u);  // every 8th of 8100, from the 5th on
  CHECK_FALSE(coarse.coarse.trace.empty());
  const auto exact = brenier_positions(g.mesh, g.problem.points, full.weights);
  const auto& approx = coarse.positions;
  REQUIRE(approx.size() == exact.size());
  const double coarse_spacing = 1.0 / std::sqrt(1000.0);
  double worst = 0, sum2 = 0;
  for (std::size_t i = 0; i < exact.size(); ++i) {
    const double d = (exact[i] - approx[i]).norm();
    worst = std::max(worst, d);
    sum2 += d * d;
  }
  const double rms = std::sqrt(sum2 / exact.size());
  MESSAGE("coarse vs full Brenier positions: rms " << rms / coarse_spacing << ", max " << worst / coarse_spacing
                                                   << " coarse spacings");
  CHECK(rms <= 0.1 * coarse_spacing);  // measured 0.056
  CHECK(worst <= 0.75 * coarse_spacing);  // measured 0.48, at the boundary layer
}

TEST_CASE("solve_coarse_ot: bad resolutions and bad points are InputError") {
  GridProblem g = grid_problem(20);
  CHECK_THROWS_AS(solve_coarse_ot(g.problem, 0), InputError);
  g.problem.points[5].x() = std::nan("");
  CHECK_THROWS_AS(solve_coarse_ot(g.problem, 100), InputError);
  g = grid_problem(20);
  g.problem.masses[3] = 0;
  CHECK_THROWS_AS(solve_coarse_ot(g.problem, 100), InputError);
}

TEST_CASE("pipeline: a coarse OT on the bundled sample keeps the density and a valid grid") {
  const PolygonSoup soup = bundled_face();
  for (const double amplitude : {0.0, 3.0}) {
    CAPTURE(amplitude);
    PipelineSpec spec = testing::bump_spec(soup, amplitude, 800);
    spec.ot_points = {OtPoints::Mode::count, 1500};
    const PipelineResult r = run_pipeline(soup, spec);
    testing::check_result(r, spec, true);
    CHECK(testing::bad_quads_off_corners(r).empty());
    CHECK(r.report.ot_resolution == "coarse");
    CHECK(r.report.ot_points >= 1500);
    CHECK(r.report.ot_points < r.mesh.num_vertices() / 2);
    CHECK(static_cast<int>(r.trace.ot.size()) == r.report.ot_iterations);
    CHECK(r.report.ot_iterations > 0);
    if (amplitude > 0) {
      CHECK(r.report.density_fidelity.slope == doctest::Approx(-1.0).epsilon(0.1));
      CHECK(r.report.density_fidelity.r_squared >= 0.9);
    } else {
      CHECK(r.report.area_fidelity.after_ot.std < 0.5 * r.report.area_fidelity.conformal.std);
    }
  }
}

TEST_CASE("pipeline: the bundled sample is solved on all its vertices by default and with auto") {
  const PolygonSoup soup = bundled_face();
  PipelineSpec spec = testing::bump_spec(soup, 0.0, 400);
  for (const OtPoints::Mode mode : {OtPoints::Mode::all, OtPoints::Mode::automatic}) {
    spec.ot_points.mode = mode;
    const PipelineResult r = run_pipeline(soup, spec);
    CHECK(r.report.ot_resolution == "all");
    CHECK(r.report.ot_points == r.mesh.num_vertices());
  }
}

TEST_CASE("pipeline: a coarse O-grid run and coarse snapshots") {
  const PolygonSoup soup = bundled_face();
  PipelineSpec spec = testing::bump_spec(soup, 3.0, 600);
  spec.layout = Layout::ogrid;
  spec.ot_points = {OtPoints::Mode::count, 1500};
  int snapshots_taken = 0;
  const SnapshotRequest snapshots{1, [&](int, const QuadMesh& q) {
                                    ++snapshots_taken;
                                    CHECK_FALSE(q.quads.empty());
                                  }};
  const PipelineResult r = run_pipeline(soup, spec, {}, {}, snapshots);
  CHECK(r.report.ot_resolution == "coarse");
  CHECK(r.report.inverted_after_repair == 0);
  CHECK(r.report.quality.non_positive_jacobian == 0);
  CHECK(snapshots_taken == r.report.ot_iterations);
  CHECK(r.report.density_fidelity.slope == doctest::Approx(-1.0).epsilon(0.1));
}

TEST_CASE("pipeline: a coarse OT with centroid placement is refused with its pointer, before any map") {
  const PolygonSoup soup = bundled_face();
  PipelineSpec spec = testing::bump_spec(soup, 0.0, 400);
  spec.placement = VertexPlacement::centroid;
  spec.ot_points = {OtPoints::Mode::count, 1000};
  std::vector<std::string> stages;
  const ProgressSink progress = [&](const ProgressEvent& e) { stages.push_back(e.stage); };
  try {
    run_pipeline(soup, spec, progress);
    FAIL("expected InputError");
  } catch (const InputError& e) {
    CHECK(e.code() == "invalid-spec");
    CHECK(std::string(e.what()).find("/solver/ot_points") != std::string::npos);
  }
  CHECK(std::find(stages.begin(), stages.end(), "conformal") == stages.end());
}
