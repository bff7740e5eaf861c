// The quad-quality post-pass on one pipeline run, as one markdown table row: gate counts, min
// scaled Jacobian, angle range and density fidelity before and after smooth_quads.
// Usage: bench_smoothing MESH [--bump AMPLITUDE] [--quads N] [--header] [--obj OUT_PREFIX]
// --bump puts a Gaussian bump (sigma 10% of the bounding diagonal) on the most protruding vertex,
// so rho goes from 1 to 1 + AMPLITUDE. --obj writes OUT_PREFIX_before.obj and _after.obj.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/common/errors.h"
#include "core/mesh/mesh_io.h"
#include "core/pipeline/fidelity.h"
#include "core/pipeline/pipeline.h"
#include "core/quad/param_locator.h"
#include "core/quad/quad_smoothing.h"
#include "tests/support/landmarks.h"

using namespace otquad;

namespace {

void print_side(const QuadGateSummary& g, const DensityFidelity& d) {
  std::printf(" %ld | %ld | %ld | %.3f | %.1f-%.1f | %.3f | %.3f |", g.non_positive_jacobian, g.below_sj_0_3,
              g.angle_outside_30_150, g.min_scaled_jacobian, g.min_angle_deg, g.max_angle_deg, d.slope, d.r_squared);
}

}  // namespace

int main(int argc, char** argv) {
  std::string mesh_path, obj_prefix;
  double bump = 0;
  int quads = 2000;
  bool header = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--bump" && i + 1 < argc) bump = std::atof(argv[++i]);
    else if (a == "--quads" && i + 1 < argc) quads = std::atoi(argv[++i]);
    else if (a == "--obj" && i + 1 < argc) obj_prefix = argv[++i];
    else if (a == "--header") header = true;
    else mesh_path = a;
  }
  if (header) {
    std::printf("| mesh | rho max | quads | before: SJ<=0 | SJ<0.3 | angle out | min SJ | angles | slope | R^2 |"
                " after: SJ<=0 | SJ<0.3 | angle out | min SJ | angles | slope | R^2 | rounds | nodes moved |"
                " max dA/A | off-surface | pass s |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  }
  if (mesh_path.empty()) return 0;
  const std::string name = std::filesystem::path(mesh_path).filename().string();
  try {
    const PolygonSoup soup = read_polygon_soup(mesh_path);
    PipelineSpec spec;
    spec.quads.target_count = quads;
    if (bump != 0) {
      GaussianBump b;
      b.vertex = testing::protruding_vertex(soup);
      b.sigma = 0.1 * testing::bounding_diagonal(soup);
      b.amplitude = bump;
      spec.density.bumps.push_back(b);
    }
    PipelineResult result = run_pipeline(soup, spec);
    const ParamLocator locator(result.mesh, result.uv);
    const DensityFidelity before =
        density_fidelity(result.quads, rho_at_nodes(result.quads, result.mesh, result.uv, result.rho));
    if (!obj_prefix.empty()) write_quad_mesh(obj_prefix + "_before.obj", result.quads);
    const NodeConstraints constraints = rectangle_constraints(result.quads, result.report.domain);
    const QuadSmoothingReport r = smooth_quads(result.quads, locator, constraints);
    const DensityFidelity after =
        density_fidelity(result.quads, rho_at_nodes(result.quads, result.mesh, result.uv, result.rho));
    if (!obj_prefix.empty()) write_quad_mesh(obj_prefix + "_after.obj", result.quads);
    std::printf("| %s | %.3g | %zu |", name.c_str(), result.report.rho_max, result.quads.quads.size());
    print_side(r.before, before);
    print_side(r.after, after);
    std::printf(" %d | %ld | %.3f | %d | %.2f |\n", r.rounds, r.nodes_moved, r.max_area_change, r.nodes_off_surface,
                r.seconds);
  } catch (const std::exception& e) {
    std::printf("| %s | failed: %s |\n", name.c_str(), e.what());
    return 2;
  }
  return 0;
}
