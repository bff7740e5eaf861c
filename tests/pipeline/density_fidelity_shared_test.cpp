// The density promise at the benchmark's size (4000 quads, 9:1 nose bump) on the scans that
// missed it before the quads were equidistributed (BENCHMARKS.md, session 3: human_brain_48k
// rectangle slope -0.886, aphrodite_56k R^2 0.888 / 0.872, lion_8k O-grid R^2 0.847).
// Skipped when ../shared is absent; slow.
#include <doctest/doctest.h>

#include <string>

#include "core/mesh/mesh_io.h"
#include "core/pipeline/pipeline.h"
#include "tests/pipeline/pipeline_checks.h"
#include "tests/support/test_data.h"

using namespace otquad;

namespace {

void check_density_promise(const std::string& name, Layout layout) {
  const auto data = testing::shared_data_or_skip(("density promise " + name).c_str());
  if (!data) return;
  const PolygonSoup soup = read_polygon_soup(*data + "/meshes/" + name);
  PipelineSpec spec = testing::bump_spec(soup, 8.0, 4000);
  spec.layout = layout;
  const PipelineResult r = run_pipeline(soup, spec);
  const DensityFidelity& fit = r.report.density_fidelity;
  MESSAGE(name << " " << r.report.layout << ": slope " << fit.slope << ", R^2 " << fit.r_squared
               << ", equidistribution std " << r.report.equidistribution.std_before << " -> "
               << r.report.equidistribution.std_after);
  CHECK(r.report.equidistribution.std_after < r.report.equidistribution.std_before);
  CHECK(fit.slope == doctest::Approx(-1.0).epsilon(0.1));
  CHECK(fit.r_squared >= 0.9);
}

}  // namespace

TEST_CASE("density promise: lion_8k O-grid, 4000 quads, 9:1 bump") {
  check_density_promise("lion_8k.obj", Layout::ogrid);
}

TEST_CASE("density promise: human_brain_48k rectangle, 4000 quads, 9:1 bump") {
  check_density_promise("human_brain_48k.obj", Layout::rectangle);
}

TEST_CASE("density promise: aphrodite_56k, both layouts, 4000 quads, 9:1 bump") {
  check_density_promise("aphrodite_56k.obj", Layout::rectangle);
  check_density_promise("aphrodite_56k.obj", Layout::ogrid);
}
