// The whole `otquad run` job on one mesh, timed per stage, as one markdown table row.
// Usage: bench_pipeline MESH [--bump AMPLITUDE] [--tolerance T] [--quads N] [--layout L] [--ot-points N|all|auto] [--header]
// --bump puts a Gaussian bump on the most protruding vertex (the nose of a face scan), sigma 8%
// of the bounding diagonal, so rho goes from 1 to 1 + AMPLITUDE. Run one mesh per process so the
// peak memory column belongs to that run (bench/pipeline_table.sh does this).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <Eigen/Geometry>

#include "bench/bench_support.h"
#include "core/common/errors.h"
#include "core/mesh/mesh_io.h"
#include "core/pipeline/fidelity.h"
#include "core/pipeline/pipeline.h"
#include "core/quad/quad_mesh.h"
#include "tests/support/landmarks.h"

using namespace otquad;

namespace {

// The Figure-9 measure at the quads' scale: std over quads of log(rho x surface area), 0 when
// every quad carries the same share of the density.
double quad_log_area_std(const PipelineResult& result) {
  const std::vector<double> rho = rho_at_nodes(result.quads, result.mesh, result.uv, result.rho);
  double sum = 0, sum2 = 0;
  long n = 0;
  for (const auto& q : result.quads.quads) {
    const auto &a = result.quads.nodes[q[0]], &b = result.quads.nodes[q[1]], &c = result.quads.nodes[q[2]],
               &d = result.quads.nodes[q[3]];
    const double area = 0.5 * ((b - a).cross(c - a).norm() + (c - a).cross(d - a).norm());
    const double r = 0.25 * (rho[q[0]] + rho[q[1]] + rho[q[2]] + rho[q[3]]);
    if (!(area > 0) || !(r > 0)) continue;
    const double x = std::log(area * r);
    sum += x, sum2 += x * x, ++n;
  }
  return n > 1 ? std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n))) : 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  bench::use_program_allocator_settings();
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_pipeline MESH [--bump A] [--tolerance T] [--quads N] [--layout rectangle|ogrid|auto] [--ot-points N|all|auto] [--header]\n");
    return 1;
  }
  std::string mesh_path;
  double bump = 0, tolerance = 1e-3;
  int quads = 4000;
  bool header = false;
  Layout layout = Layout::rectangle;
  OtPoints ot_points;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--bump" && i + 1 < argc) bump = std::atof(argv[++i]);
    else if (a == "--tolerance" && i + 1 < argc) tolerance = std::atof(argv[++i]);
    else if (a == "--quads" && i + 1 < argc) quads = std::atoi(argv[++i]);
    else if (a == "--layout" && i + 1 < argc) {
      const std::string l = argv[++i];
      layout = l == "ogrid" ? Layout::ogrid : l == "auto" ? Layout::automatic : Layout::rectangle;
    } else if (a == "--ot-points" && i + 1 < argc) {
      const std::string p = argv[++i];
      ot_points = p == "all"    ? OtPoints{OtPoints::Mode::all, 0}
                  : p == "auto" ? OtPoints{OtPoints::Mode::automatic, 0}
                                : OtPoints{OtPoints::Mode::count, std::atoi(p.c_str())};
    } else if (a == "--header") header = true;
    else mesh_path = a;
  }
  if (header) {
    std::printf("| mesh | V | layout | rho max | tol | load s | check s | conformal s | OT s | quads s | write s | total s | OT its/evals | slope | R^2 | fig-9 std | min SJ | SJ<=0 | angles deg | peak MiB | OT pts | quad fig-9 std |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  }
  if (mesh_path.empty()) return 0;
  try {
    PolygonSoup soup;
    const double load = bench::seconds_of([&] { soup = read_polygon_soup(mesh_path); });
    PipelineSpec spec;
    spec.solver.tolerance = tolerance;
    spec.quads.target_count = quads;
    spec.layout = layout;
    spec.ot_points = ot_points;
    if (bump != 0) spec.density.bumps.push_back(testing::nose_bump(soup, bump));
    PipelineResult result;
    const double run = bench::seconds_of([&] { result = run_pipeline(soup, spec); });
    const auto out = std::filesystem::temp_directory_path() / "otquad_bench_pipeline.obj";
    const double write = bench::seconds_of([&] { write_quad_mesh(out.string(), result.quads); });
    std::filesystem::remove(out);
    const auto& r = result.report;
    std::printf("| %s | %d | %s | %.3g | %.0e | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %d/%d | %.3f | %.3f | %.4f | %.3f | %ld | %.0f-%.0f | %.0f | %d | %.4f |\n",
                std::filesystem::path(mesh_path).filename().c_str(), soup.num_vertices(), r.layout.c_str(), r.rho_max, tolerance, load,
                r.seconds.check, r.seconds.conformal, r.seconds.ot, r.seconds.quads, write, load + run + write,
                r.ot_iterations, r.ot_evaluations, r.density_fidelity.slope, r.density_fidelity.r_squared,
                r.area_fidelity.after_ot.std, r.quality.scaled_jacobian.min, r.quality.non_positive_jacobian,
                r.quality.min_angle_deg.min, r.quality.max_angle_deg.max, bench::peak_rss_mib(), r.ot_points, quad_log_area_std(result));
  } catch (const std::exception& e) {
    std::printf("| %s | failed: %s |\n", std::filesystem::path(mesh_path).filename().c_str(), e.what());
    return 2;
  }
  return 0;
}
