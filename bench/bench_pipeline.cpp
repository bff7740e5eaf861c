// The whole `otquad run` job on one mesh, timed per stage, as one markdown table row.
// Usage: bench_pipeline MESH [--bump AMPLITUDE] [--tolerance T] [--quads N] [--layout L] [--ot-points N|all|auto] [--no-smoothing] [--max-area-change B] [--diagnose] [--header]
// --bump puts a Gaussian bump on the most protruding vertex (the nose of a face scan), sigma 8%
// of the bounding diagonal, so rho goes from 1 to 1 + AMPLITUDE. Run one mesh per process so the
// peak memory column belongs to that run (bench/pipeline_table.sh does this).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

#include <Eigen/Geometry>

#include "bench/bench_support.h"
#include "core/common/errors.h"
#include "core/mesh/mesh_io.h"
#include "core/pipeline/fidelity.h"
#include "core/pipeline/pipeline.h"
#include "core/quad/param_locator.h"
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


// Where the per-quad density error comes from (--diagnose). log(chord area x rho at the nodes)
// splits exactly into four terms, each measured per quad from a k x k bilinear subdivision of
// the quad in the parameter domain mapped through the PL parameterisation:
//   param    log P               the quad's parameter area (the template's, unless smoothing moved it)
//   map      log (M / P)         M = rho-weighted surface area of the patch: the OT + placement error
//   rho      log (rho_n A / M)   rho at the nodes against the patch's mean rho M / A
//   chord    log (C / A)         the quad's own (chord) area C against its patch's area A
// Each term's slope on x = log rho_n adds to -1 to give the fit's slope; its std shows its share of
// the scatter.
struct Fit {
  double slope = 0, r2 = 0;
  long n = 0;
};
Fit fit_line(const std::vector<double>& x, const std::vector<double>& y) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  const long n = static_cast<long>(x.size());
  for (long i = 0; i < n; ++i) sx += x[i], sy += y[i], sxx += x[i] * x[i], sxy += x[i] * y[i], syy += y[i] * y[i];
  Fit f;
  f.n = n;
  if (n < 3) return f;
  const double vx = sxx - sx * sx / n, vy = syy - sy * sy / n, c = sxy - sx * sy / n;
  if (vx <= 0) return f;
  f.slope = c / vx;
  f.r2 = vy > 0 ? c * c / (vx * vy) : 1;
  return f;
}
double std_of(const std::vector<double>& v) {
  double s = 0, s2 = 0;
  for (double x : v) s += x, s2 += x * x;
  const double n = static_cast<double>(v.size());
  return n > 1 ? std::sqrt(std::max(0.0, s2 / n - (s / n) * (s / n))) : 0.0;
}

void diagnose(const PipelineResult& result) {
  const QuadMesh& q = result.quads;
  const ParamLocator locator(result.mesh, result.uv);
  auto rho_at = [&](const ParamLocation& l) {
    const auto& t = result.mesh.faces[l.triangle];
    return l.bary[0] * result.rho[t[0]] + l.bary[1] * result.rho[t[1]] + l.bary[2] * result.rho[t[2]];
  };
  const std::vector<double> node_rho = rho_at_nodes(q, result.mesh, result.uv, result.rho);
  // Quads on the border: an edge used by one quad only.
  std::map<std::pair<int, int>, int> edge_use;
  for (const auto& quad : q.quads)
    for (int k = 0; k < 4; ++k) ++edge_use[std::minmax(quad[k], quad[(k + 1) % 4])];
  constexpr int k = 8;
  std::vector<double> x, y_chord, y_patch, x_centre, x_mean, t_param, t_map, t_rho, t_chord;
  std::vector<char> border;
  for (const auto& quad : q.quads) {
    const Eigen::Vector2d p[4] = {q.params[quad[0]], q.params[quad[1]], q.params[quad[2]], q.params[quad[3]]};
    const Eigen::Vector3d* n3[4] = {&q.nodes[quad[0]], &q.nodes[quad[1]], &q.nodes[quad[2]], &q.nodes[quad[3]]};
    const double chord = 0.5 * ((*n3[1] - *n3[0]).cross(*n3[2] - *n3[0]).norm() + (*n3[2] - *n3[0]).cross(*n3[3] - *n3[0]).norm());
    const double param = 0.5 * std::abs((p[2] - p[0]).x() * (p[3] - p[1]).y() - (p[2] - p[0]).y() * (p[3] - p[1]).x());
    const double rn = 0.25 * (node_rho[quad[0]] + node_rho[quad[1]] + node_rho[quad[2]] + node_rho[quad[3]]);
    std::vector<Eigen::Vector3d> s3((k + 1) * (k + 1));
    std::vector<double> sr((k + 1) * (k + 1));
    for (int j = 0; j <= k; ++j)
      for (int i = 0; i <= k; ++i) {
        const double u = double(i) / k, v = double(j) / k;
        const Eigen::Vector2d s = (1 - u) * (1 - v) * p[0] + u * (1 - v) * p[1] + u * v * p[2] + (1 - u) * v * p[3];
        const ParamLocation l = locator.locate(s);
        s3[j * (k + 1) + i] = locator.surface_point(l);
        sr[j * (k + 1) + i] = rho_at(l);
      }
    double patch = 0, mass = 0;
    for (int j = 0; j < k; ++j)
      for (int i = 0; i < k; ++i) {
        const int a = j * (k + 1) + i, b = a + 1, c = a + k + 2, d = a + k + 1;
        const double ar = 0.5 * ((s3[b] - s3[a]).cross(s3[c] - s3[a]).norm() + (s3[c] - s3[a]).cross(s3[d] - s3[a]).norm());
        patch += ar;
        mass += ar * 0.25 * (sr[a] + sr[b] + sr[c] + sr[d]);
      }
    if (!(chord > 0) || !(param > 0) || !(patch > 0) || !(rn > 0)) continue;
    x.push_back(std::log(rn));
    y_chord.push_back(std::log(chord));
    y_patch.push_back(std::log(patch));
    x_centre.push_back(std::log(sr[(k / 2) * (k + 1) + k / 2]));
    x_mean.push_back(std::log(mass / patch));
    t_param.push_back(std::log(param));
    t_map.push_back(std::log(mass / param));
    t_rho.push_back(std::log(rn * patch / mass));
    t_chord.push_back(std::log(chord / patch));
    bool b = false;
    for (int e = 0; e < 4; ++e) b = b || edge_use[std::minmax(quad[e], quad[(e + 1) % 4])] == 1;
    border.push_back(b);
  }
  auto line = [&](const char* name, const std::vector<double>& xs, const std::vector<double>& ys) {
    const Fit f = fit_line(xs, ys);
    std::vector<double> r(xs.size());
    for (size_t i = 0; i < xs.size(); ++i) r[i] = xs[i] + ys[i];
    std::printf("  fit %-34s slope %.3f R^2 %.3f fig9-std %.4f n %ld\n", name, f.slope, f.r2, std_of(r), f.n);
  };
  line("chord area ~ rho at nodes (report)", x, y_chord);
  line("chord area ~ rho at centre", x_centre, y_chord);
  line("chord area ~ patch-mean rho", x_mean, y_chord);
  line("patch area ~ rho at nodes", x, y_patch);
  line("patch area ~ patch-mean rho", x_mean, y_patch);
  auto subset = [&](bool want_border, const std::vector<double>& v) {
    std::vector<double> out;
    for (size_t i = 0; i < v.size(); ++i)
      if (bool(border[i]) == want_border) out.push_back(v[i]);
    return out;
  };
  line("interior quads (report measure)", subset(false, x), subset(false, y_chord));
  line("border quads (report measure)", subset(true, x), subset(true, y_chord));
  auto term = [&](const char* name, const std::vector<double>& t) {
    std::printf("  term %-8s std %.4f slope-on-log-rho %+.3f  (interior std %.4f, border std %.4f)\n", name, std_of(t),
                fit_line(x, t).slope, std_of(subset(false, t)), std_of(subset(true, t)));
  };
  term("param", t_param);
  term("map", t_map);
  term("rho", t_rho);
  term("chord", t_chord);
}

}  // namespace

int main(int argc, char** argv) {
  app::configure_process_memory(argv);
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_pipeline MESH [--bump A] [--tolerance T] [--quads N] [--layout rectangle|ogrid|auto] [--ot-points N|all|auto] [--no-smoothing] [--max-area-change B] [--diagnose] [--header]\n");
    return 1;
  }
  std::string mesh_path;
  double bump = 0, tolerance = 1e-3, max_area_change = PipelineSpec{}.quads.max_area_change;
  int quads = 4000;
  bool header = false, diagnostics = false, smoothing = true;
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
    else if (a == "--diagnose") diagnostics = true;
    else if (a == "--no-smoothing") smoothing = false;
    else if (a == "--max-area-change" && i + 1 < argc) max_area_change = std::atof(argv[++i]);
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
    spec.quads.smoothing = smoothing;
    spec.quads.max_area_change = max_area_change;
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
    if (diagnostics) {
      std::printf("  quality gates: %ld of %d quads fail (scaled Jacobian < 0.3: %ld, angle < 30: %ld, > 150: %ld)\n",
                  r.quality.failing_any_gate, r.num_quads, r.quality.below_sj_0_3, r.quality.angle_below_30,
                  r.quality.angle_above_150);
      std::printf("  equidistribution: %d steps, quad std %.4f -> %.4f, %.3f s\n", r.equidistribution.steps,
                  r.equidistribution.std_before, r.equidistribution.std_after, r.equidistribution.seconds);
      diagnose(result);
    }
  } catch (const std::exception& e) {
    std::printf("| %s | failed: %s |\n", std::filesystem::path(mesh_path).filename().c_str(), e.what());
    return 2;
  }
  return 0;
}
