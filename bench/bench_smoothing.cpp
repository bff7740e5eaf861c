// The quad-quality post-pass on one pipeline run, as one markdown table row: gate counts, min
// scaled Jacobian, angle range and density fidelity before and after smooth_quads.
// Usage: bench_smoothing MESH [--bump AMPLITUDE] [--tolerance T] [--quads N] [--layout rectangle|ogrid]
//        [--header] [--obj OUT_PREFIX] [--cache FILE]
//        [--rounds R] [--ring K] [--steps S] [--area MAX_DA_OVER_A]   (QuadSmoothingOptions)
// The pipeline runs without its own post-pass, so "before" is the raw pull-back. --cache keeps the
// pipeline's result in FILE (written when missing, read otherwise) so option sweeps skip OT.
// The pipeline's spec is bench_pipeline's (4000 quads, tolerance 1e-3, the same --bump: a Gaussian
// bump on the most protruding vertex, rho from 1 to 1 + AMPLITUDE), so rows match its table.
// --obj writes OUT_PREFIX_before.obj and _after.obj.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <filesystem>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "core/common/errors.h"
#include "core/mesh/mesh_io.h"
#include "core/pipeline/fidelity.h"
#include "core/pipeline/pipeline.h"
#include "core/quad/param_locator.h"
#include "core/quad/quad_smoothing.h"
#include "tests/support/landmarks.h"

using namespace otquad;

namespace {

// What the post-pass needs from a pipeline run, raw in native byte order (a local cache only).
struct Cached {
  TriMesh mesh;
  std::vector<Eigen::Vector2d> uv;
  std::vector<double> rho;
  QuadMesh quads;
  NodeConstraints constraints;
  std::string layout;
  double rho_max = 0;
};

template <class T>
void put(std::ofstream& out, const std::vector<T>& v) {
  const size_t n = v.size();
  out.write(reinterpret_cast<const char*>(&n), sizeof n);
  out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
}

template <class T>
void get(std::ifstream& in, std::vector<T>& v) {
  size_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  v.resize(n);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
}

struct CacheHeader {
  double lo[2], hi[2], radius, rho_max;
  int ogrid;
};

// The cached arrays in file order, for save and load alike (C is Cached or const Cached).
template <class C, class F>
void each_array(C& c, F&& f) {
  f(c.mesh.positions);
  f(c.mesh.faces);
  f(c.uv);
  f(c.rho);
  f(c.quads.nodes);
  f(c.quads.params);
  f(c.quads.node_triangle);
  f(c.quads.quads);
}

void save(const std::string& path, const Cached& c, const CacheHeader& h) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(&h), sizeof h);
  each_array(c, [&](const auto& v) { put(out, v); });
}

bool load(const std::string& path, Cached& c, CacheHeader& h) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  in.read(reinterpret_cast<char*>(&h), sizeof h);
  each_array(c, [&](auto& v) { get(in, v); });
  return static_cast<bool>(in);
}

void print_side(const QuadGateSummary& g, const DensityFidelity& d) {
  std::printf(" %ld | %ld | %ld | %.3f | %.1f-%.1f | %.3f | %.3f |", g.non_positive_jacobian, g.below_sj_0_3,
              g.angle_outside_30_150, g.min_scaled_jacobian, g.min_angle_deg, g.max_angle_deg, d.slope, d.r_squared);
}

// What lies under each folded quad: the uv triangles whose centroid is inside its parameter box,
// their least uv / surface area ratio against the median ratio of the mesh, their largest
// anisotropy (sigma_max / sigma_min of the surface-to-uv map), whether one is on the border, and
// the largest dihedral angle between two of them (a crease).
void describe_folds(const PipelineResult& result, const NodeConstraints& constraints) {
  const TriMesh& mesh = result.mesh;
  const auto& uv = result.uv;
  std::vector<double> ratio(mesh.num_faces());
  std::vector<Eigen::Vector3d> normal(mesh.num_faces());
  std::vector<char> border_face(mesh.num_faces(), 0);
  std::vector<int> vertex_on_border(mesh.num_vertices(), 0);
  {
    std::vector<std::pair<int, int>> edges;
    for (const auto& f : mesh.faces)
      for (int k = 0; k < 3; ++k) edges.emplace_back(std::minmax(f[k], f[(k + 1) % 3]));
    std::sort(edges.begin(), edges.end());
    for (size_t e = 0; e < edges.size();) {
      size_t end = e;
      while (end < edges.size() && edges[end] == edges[e]) ++end;
      if (end - e == 1) vertex_on_border[edges[e].first] = vertex_on_border[edges[e].second] = 1;
      e = end;
    }
  }
  for (int t = 0; t < mesh.num_faces(); ++t) {
    const auto& f = mesh.faces[t];
    const Eigen::Vector3d n = (mesh.positions[f[1]] - mesh.positions[f[0]]).cross(mesh.positions[f[2]] - mesh.positions[f[0]]);
    const Eigen::Vector2d a = uv[f[1]] - uv[f[0]], b = uv[f[2]] - uv[f[0]];
    ratio[t] = 0.5 * (a.x() * b.y() - a.y() * b.x()) / (0.5 * n.norm());
    normal[t] = n.normalized();
    for (int v : f) border_face[t] |= vertex_on_border[v];
  }
  std::vector<double> sorted = ratio;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  const QuadQuality all = measure_quad_quality(result.quads, static_cast<int>(result.quads.quads.size()));
  for (const QuadDefect& d : all.worst) {
    if (d.shape.scaled_jacobian > 0) continue;
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
    bool border_node = false;
    for (int id : result.quads.quads[d.quad]) {
      lo = lo.cwiseMin(result.quads.params[id]);
      hi = hi.cwiseMax(result.quads.params[id]);
      border_node |= constraints.role[id] != NodeRole::free;
    }
    int count = 0, border = 0;
    double min_ratio = 1e300, max_aniso = 0, max_dihedral = 0;
    std::vector<int> under;
    for (int t = 0; t < mesh.num_faces(); ++t) {
      const auto& f = mesh.faces[t];
      const Eigen::Vector2d c = (uv[f[0]] + uv[f[1]] + uv[f[2]]) / 3;
      if ((c.array() < lo.array()).any() || (c.array() > hi.array()).any()) continue;
      under.push_back(t);
      ++count;
      border += border_face[t];
      min_ratio = std::min(min_ratio, ratio[t] / median);
      Eigen::Matrix<double, 3, 2> X;
      Eigen::Matrix2d U;
      X.col(0) = mesh.positions[f[1]] - mesh.positions[f[0]];
      X.col(1) = mesh.positions[f[2]] - mesh.positions[f[0]];
      U.col(0) = uv[f[1]] - uv[f[0]];
      U.col(1) = uv[f[2]] - uv[f[0]];
      Eigen::JacobiSVD<Eigen::Matrix<double, 3, 2>> svd(X * U.inverse());
      max_aniso = std::max(max_aniso, svd.singularValues()[0] / svd.singularValues()[1]);
    }
    for (int a : under)
      for (int b : under) max_dihedral = std::max(max_dihedral, std::acos(std::clamp(normal[a].dot(normal[b]), -1.0, 1.0)) * 180 / M_PI);
    std::fprintf(stderr, "  fold quad %d SJ %.3f angles %.0f-%.0f border-node %d: %d tris (%d at border), "
                 "min area ratio/median %.2e, max anisotropy %.1f, max normal spread %.0f deg\n",
                 d.quad, d.shape.scaled_jacobian, d.shape.min_angle_deg, d.shape.max_angle_deg, int(border_node), count,
                 border, min_ratio, max_aniso, max_dihedral);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string mesh_path, obj_prefix, cache, layout = "rectangle";
  double bump = 0, tolerance = 1e-3;
  int quads = 4000;
  bool header = false, diagnose = false;
  QuadSmoothingOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--bump" && i + 1 < argc) bump = std::atof(argv[++i]);
    else if (a == "--tolerance" && i + 1 < argc) tolerance = std::atof(argv[++i]);
    else if (a == "--quads" && i + 1 < argc) quads = std::atoi(argv[++i]);
    else if (a == "--obj" && i + 1 < argc) obj_prefix = argv[++i];
    else if (a == "--header") header = true;
    else if (a == "--layout" && i + 1 < argc) layout = argv[++i];
    else if (a == "--cache" && i + 1 < argc) cache = argv[++i];
    else if (a == "--diagnose") diagnose = true;
    else if (a == "--rounds" && i + 1 < argc) options.max_rounds = std::atoi(argv[++i]);
    else if (a == "--ring" && i + 1 < argc) options.max_ring = std::atoi(argv[++i]);
    else if (a == "--steps" && i + 1 < argc) options.steps_per_node = std::atoi(argv[++i]);
    else if (a == "--area" && i + 1 < argc) options.max_area_change = std::atof(argv[++i]);
    else mesh_path = a;
  }
  if (header) {
    std::printf("| mesh | rho max | quads | before: SJ<=0 | SJ<0.3 | angle out | min SJ | angles | slope | R^2 |"
                " after: SJ<=0 | SJ<0.3 | angle out | min SJ | angles | slope | R^2 | rounds | nodes moved |"
                " max dA/A | off-surface | pass s | pass CPU s |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  }
  if (mesh_path.empty()) return 0;
  const std::string name = std::filesystem::path(mesh_path).filename().string();
  try {
    const PolygonSoup soup = read_polygon_soup(mesh_path);
    PipelineSpec spec;
    spec.quads.target_count = quads;
    spec.solver.tolerance = tolerance;
    if (bump != 0) spec.density.bumps.push_back(testing::nose_bump(soup, bump));
    spec.quads.smoothing = false;
    spec.layout = layout == "ogrid" ? Layout::ogrid : Layout::rectangle;
    PipelineResult result;
    Cached cached;
    CacheHeader h{};
    if (!cache.empty() && load(cache, cached, h)) {
      result.mesh = std::move(cached.mesh);
      result.uv = std::move(cached.uv);
      result.rho = std::move(cached.rho);
      result.quads = std::move(cached.quads);
      result.report.domain = Box2{{h.lo[0], h.lo[1]}, {h.hi[0], h.hi[1]}};
      result.disk_radius = h.radius;
      result.report.rho_max = h.rho_max;
      result.report.layout = h.ogrid ? "ogrid" : "rectangle";
    } else {
      result = run_pipeline(soup, spec);
      if (!cache.empty()) {
        const Box2& d = result.report.domain;
        h = {{d.lo.x(), d.lo.y()}, {d.hi.x(), d.hi.y()}, result.disk_radius, result.report.rho_max,
             result.report.layout == "ogrid"};
        cached.mesh = result.mesh;
        cached.uv = result.uv;
        cached.rho = result.rho;
        cached.quads = result.quads;
        save(cache, cached, h);
      }
    }
    const ParamLocator locator(result.mesh, result.uv);
    const DensityFidelity before =
        density_fidelity(result.quads, rho_at_nodes(result.quads, result.mesh, result.uv, result.rho));
    if (!obj_prefix.empty()) write_quad_mesh(obj_prefix + "_before.obj", result.quads);
    const NodeConstraints constraints = result.report.layout == "ogrid"
                                            ? disk_constraints(result.quads, Eigen::Vector2d::Zero(), result.disk_radius)
                                            : rectangle_constraints(result.quads, result.report.domain);
    // CPU seconds as well as wall: the build machine is shared, and the pass is single-threaded.
    const std::clock_t cpu_start = std::clock();
    const QuadSmoothingReport r = smooth_quads(result.quads, locator, constraints, options);
    const double cpu_seconds = double(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    const DensityFidelity after =
        density_fidelity(result.quads, rho_at_nodes(result.quads, result.mesh, result.uv, result.rho));
    if (!obj_prefix.empty()) write_quad_mesh(obj_prefix + "_after.obj", result.quads);
    const QuadQuality quality = measure_quad_quality(result.quads, 5);
    std::fprintf(stderr, "%s: inverted uv triangles before/after repair %d/%d, domain %.3f x %.3f\n", name.c_str(),
                 result.report.inverted_before_repair, result.report.inverted_after_repair,
                 result.report.domain.width(), result.report.domain.height());
    for (const QuadDefect& d : quality.worst)
      std::fprintf(stderr, "  worst quad %d: SJ %.3f angles %.1f-%.1f at param (%.3f, %.3f)\n", d.quad,
                   d.shape.scaled_jacobian, d.shape.min_angle_deg, d.shape.max_angle_deg, d.param_centre.x(),
                   d.param_centre.y());
    if (diagnose) {
      const QuadQuality all = measure_quad_quality(result.quads, static_cast<int>(result.quads.quads.size()));
      int failing = 0, at_border = 0, at_corner = 0;
      for (const QuadDefect& d : all.worst) {
        if (d.fails.empty()) continue;
        ++failing;
        bool border = false, corner = false;
        for (int id : result.quads.quads[d.quad]) {
          border |= constraints.role[id] != NodeRole::free;
          corner |= constraints.role[id] == NodeRole::fixed;
        }
        at_border += border;
        at_corner += corner;
      }
      std::fprintf(stderr, "  failing after: %d, touching the border %d, a corner %d\n", failing, at_border, at_corner);
    }
    if (diagnose) describe_folds(result, constraints);
    if (diagnose && !quality.worst.empty()) {
      const int f = quality.worst[0].quad;
      Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
      for (int id : result.quads.quads[f]) {
        const auto& p = result.quads.params[id];
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
        const ParamLocation w = locator.locate(p);
        std::fprintf(stderr, "   node %d role %d param (%.4f %.4f) tri %d inside %d pos (%.4f %.4f %.4f)\n", id,
                     int(constraints.role[id]), p.x(), p.y(), w.triangle, int(w.inside), result.quads.nodes[id].x(),
                     result.quads.nodes[id].y(), result.quads.nodes[id].z());
      }
      int count = 0;
      for (int t = 0; t < result.mesh.num_faces(); ++t) {
        const auto& tri = result.mesh.faces[t];
        Eigen::Vector2d c = (result.uv[tri[0]] + result.uv[tri[1]] + result.uv[tri[2]]) / 3;
        if ((c.array() < lo.array()).any() || (c.array() > hi.array()).any()) continue;
        ++count;
        Eigen::Matrix<double, 3, 2> X;
        Eigen::Matrix2d U;
        X.col(0) = result.mesh.positions[tri[1]] - result.mesh.positions[tri[0]];
        X.col(1) = result.mesh.positions[tri[2]] - result.mesh.positions[tri[0]];
        U.col(0) = result.uv[tri[1]] - result.uv[tri[0]];
        U.col(1) = result.uv[tri[2]] - result.uv[tri[0]];
        const Eigen::Matrix<double, 3, 2> J = X * U.inverse();
        Eigen::JacobiSVD<Eigen::Matrix<double, 3, 2>> svd(J);
        if (count <= 40)
          std::fprintf(stderr, "   tri %d uv-area %.2e sigma %.3f %.3f\n", t, 0.5 * U.determinant(),
                       svd.singularValues()[0], svd.singularValues()[1]);
      }
      std::fprintf(stderr, "   %d triangles centred in the quad's box\n", count);
    }
    std::printf("| %s | %.3g | %zu |", name.c_str(), result.report.rho_max, result.quads.quads.size());
    print_side(r.before, before);
    print_side(r.after, after);
    std::printf(" %d | %ld | %.3f | %d | %.2f | %.2f |\n", r.rounds, r.nodes_moved, r.max_area_change,
                r.nodes_off_surface, r.seconds, cpu_seconds);
  } catch (const std::exception& e) {
    std::printf("| %s | failed: %s |\n", name.c_str(), e.what());
    return 2;
  }
  return 0;
}
