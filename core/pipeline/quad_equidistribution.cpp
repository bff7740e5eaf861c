#include "core/pipeline/quad_equidistribution.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <Eigen/Sparse>

#include "core/common/errors.h"
#include "core/common/timer.h"
#include "core/pipeline/fidelity.h"

namespace otquad {

// Why a correction at the quads: the OT gets every power cell's area right to the tolerance, but
// the grid is pulled back through the triangles, whose parameter areas follow from the placed
// positions only through the fitted Brenier gradient. On irregular scans that leaves each quad's
// share of the density off by 10-30 % (bench_pipeline --diagnose, "map" term: lion_8k O-grid
// std 0.30 over quads). Correcting the triangles themselves fails on those scans: their uv
// slivers invert under a twentieth of the needed displacement. The quad grid has no slivers, so
// the same correction is made there, against the promise itself (the quad's own surface area x
// rho), which also takes in what the triangles cannot show: a coarse quad over a folded surface
// has less area than the surface under it (human_brain_48k).
// The step is the linearised deformation method (Moser; Liao & Anderson): a relative parameter
// area change e^g per quad is asked of a displacement v = grad(phi), div v = g, i.e. Delta phi = g
// on the quads split into triangles, with the natural (Neumann) condition so the boundary only
// slides along itself; g = log(mean / (area x rho)), clamped, since the linearisation holds for
// small ratios.
// Steps are not refused for the surface shape; the quality pass that follows repairs shape
// (measured with 6 steps at 4000 quads, 9:1 bump, lion_8k O-grid R^2 0.847 before): refusing any
// step that adds a quad failing a gate kept R^2 at 0.935 (unrefused 0.957); undoing the moves
// around every new surface fold gave 0.900 and still left aphrodite_56k's O-grid with 11 folded
// quads after the quality pass (unrefused 4, before 5). Fewer steps are the better brake
// (kEquidistributionSteps).
namespace {

constexpr double kMaxLogRatio = 0.5;

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

double signed_area(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return 0.5 * cross2(b - a, c - a);
}

// rho (per vertex of the locator's mesh) interpolated at a located parameter point.
double rho_in(const ParamLocator& locator, const std::vector<double>& rho, const ParamLocation& where) {
  const auto& t = locator.mesh().faces[where.triangle];
  return where.bary[0] * rho[t[0]] + where.bary[1] * rho[t[1]] + where.bary[2] * rho[t[2]];
}

double rho_at(const ParamLocator& locator, const std::vector<double>& rho, const Eigen::Vector2d& p) {
  return rho_in(locator, rho, locator.locate(p));
}

// log(surface area x rho) per quad; NaN for a quad with no area.
std::vector<double> log_mass(const QuadMesh& quads, const std::vector<double>& node_rho) {
  std::vector<double> out(quads.quads.size());
  for (size_t k = 0; k < quads.quads.size(); ++k) {
    const auto& q = quads.quads[k];
    const double r = 0.25 * (node_rho[q[0]] + node_rho[q[1]] + node_rho[q[2]] + node_rho[q[3]]);
    const double m = quad_surface_area(quads, q) * r;
    out[k] = m > 0 ? std::log(m) : NAN;
  }
  return out;
}

// std of the finite values; +inf when any is not (a collapsed quad is never an improvement).
double spread(const std::vector<double>& values) {
  double sum = 0, sum2 = 0;
  for (double v : values) {
    if (!std::isfinite(v)) return INFINITY;
    sum += v, sum2 += v * v;
  }
  const double n = static_cast<double>(values.size());
  return n > 1 ? std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n))) : 0.0;
}

// Quads not strictly convex with the orientation of the whole.
long non_convex(const QuadMesh& quads, const std::vector<Eigen::Vector2d>& params, double orientation) {
  long count = 0;
  for (const auto& q : quads.quads)
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d& p = params[q[k]];
      if (!(orientation * cross2(params[q[(k + 1) % 4]] - p, params[q[(k + 3) % 4]] - p) > 0)) {
        ++count;
        break;
      }
    }
  return count;
}

// Node i of `quads` to the surface point of its parameter, with its triangle and rho.
void remap_node(QuadMesh& quads, std::vector<double>& node_rho, int i, const ParamLocator& locator,
                const std::vector<double>& rho) {
  const ParamLocation where = locator.locate(quads.params[i]);
  quads.nodes[i] = locator.surface_point(where);
  quads.node_triangle[i] = where.triangle;
  node_rho[i] = rho_in(locator, rho, where);
}

// Per node, the area-weighted mean over its triangles (each quad split along a diagonal) of
// grad(phi), phi solving Delta phi = g with g per quad.
std::vector<Eigen::Vector2d> poisson_move(const QuadMesh& quads, const std::vector<double>& g, double orientation) {
  const auto& p = quads.params;
  const int n = static_cast<int>(p.size());
  std::vector<std::array<int, 3>> tris;
  std::vector<double> tri_g;
  tris.reserve(2 * quads.quads.size());
  for (size_t k = 0; k < quads.quads.size(); ++k) {
    const auto& q = quads.quads[k];
    tris.push_back({q[0], q[1], q[2]}), tris.push_back({q[0], q[2], q[3]});
    tri_g.push_back(g[k]), tri_g.push_back(g[k]);
  }
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(9 * tris.size() + n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
  std::vector<double> area(tris.size());
  double trace = 0;
  for (size_t f = 0; f < tris.size(); ++f) {
    const auto& t = tris[f];
    area[f] = orientation * signed_area(p[t[0]], p[t[1]], p[t[2]]);
    const Eigen::Vector2d e[3] = {p[t[2]] - p[t[1]], p[t[0]] - p[t[2]], p[t[1]] - p[t[0]]};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) entries.emplace_back(t[i], t[j], e[i].dot(e[j]) / (4 * area[f]));
      trace += e[i].squaredNorm() / (4 * area[f]);
      b[t[i]] -= tri_g[f] * area[f] / 3.0;  // K phi = -integral of g psi
    }
  }
  // The Neumann problem fixes phi up to a constant: a tiny diagonal picks one.
  for (int i = 0; i < n; ++i) entries.emplace_back(i, i, 1e-10 * trace / n);
  Eigen::SparseMatrix<double> k(n, n);
  k.setFromTriplets(entries.begin(), entries.end());
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(k);
  std::vector<Eigen::Vector2d> move(n, Eigen::Vector2d::Zero());
  if (solver.info() != Eigen::Success) return move;
  const Eigen::VectorXd phi = solver.solve(b);
  std::vector<double> weight(n, 0);
  for (size_t f = 0; f < tris.size(); ++f) {
    const auto& t = tris[f];
    Eigen::Matrix2d e;
    e.row(0) = (p[t[1]] - p[t[0]]).transpose();
    e.row(1) = (p[t[2]] - p[t[0]]).transpose();
    const Eigen::Vector2d grad = e.inverse() * Eigen::Vector2d(phi[t[1]] - phi[t[0]], phi[t[2]] - phi[t[0]]);
    for (int v : t) move[v] += area[f] * grad, weight[v] += area[f];
  }
  for (int v = 0; v < n; ++v)
    if (weight[v] > 0) move[v] /= weight[v];
  return move;
}

// g per quad: log(mean mass / mass), clamped, with zero parameter-area-weighted mean so the
// Neumann problem is solvable.
std::vector<double> area_change_wanted(const QuadMesh& quads, const std::vector<double>& log_m, double orientation) {
  std::vector<double> g(log_m.size()), area(log_m.size());
  double mean = 0, total = 0;
  for (double v : log_m) mean += v;
  mean /= static_cast<double>(log_m.size());
  for (size_t k = 0; k < log_m.size(); ++k) {
    const auto& q = quads.quads[k];
    const auto& p = quads.params;
    area[k] = orientation * (signed_area(p[q[0]], p[q[1]], p[q[2]]) + signed_area(p[q[0]], p[q[2]], p[q[3]]));
    g[k] = std::clamp(mean - log_m[k], -kMaxLogRatio, kMaxLogRatio);
  }
  double weighted = 0;
  for (size_t k = 0; k < g.size(); ++k) weighted += g[k] * area[k], total += area[k];
  for (double& v : g) v -= weighted / total;
  return g;
}

void check_sizes(const QuadMesh& quads, const ParamLocator& locator, const std::vector<double>& rho,
                 const NodeConstraints& constraints) {
  if (rho.size() != static_cast<size_t>(locator.mesh().num_vertices()))
    throw InputError("rho-size", "equidistribute_quads: " + std::to_string(rho.size()) + " densities for " +
                                     std::to_string(locator.mesh().num_vertices()) + " vertices");
  const size_t n = quads.nodes.size();
  if (quads.params.size() != n || quads.node_triangle.size() != n || constraints.role.size() != n)
    throw InputError("params-size", "equidistribute_quads: parameters, triangles or roles do not match the " +
                                        std::to_string(n) + " nodes");
  for (const auto& q : quads.quads)
    for (int v : q)
      if (v < 0 || static_cast<size_t>(v) >= n)
        throw InputError("bad-quad-index", "equidistribute_quads: quad node " + std::to_string(v) + " out of range");
}

}  // namespace

EquidistributionReport equidistribute_quads(QuadMesh& quads, const ParamLocator& locator,
                                            const std::vector<double>& rho, const NodeConstraints& constraints,
                                            int max_steps) {
  check_sizes(quads, locator, rho, constraints);
  const Timer timer;
  EquidistributionReport report;
  if (quads.quads.empty()) return report;
  const int n = static_cast<int>(quads.nodes.size());
  double signed_total = 0;
  for (const auto& q : quads.quads)
    signed_total += signed_area(quads.params[q[0]], quads.params[q[1]], quads.params[q[2]]) +
                    signed_area(quads.params[q[0]], quads.params[q[2]], quads.params[q[3]]);
  const double orientation = signed_total < 0 ? -1.0 : 1.0;
  std::vector<double> node_rho(n);
  for (int i = 0; i < n; ++i) node_rho[i] = rho_at(locator, rho, quads.params[i]);
  std::vector<double> log_m = log_mass(quads, node_rho);
  double current = spread(log_m);
  report.std_before = report.std_after = current;
  if (!std::isfinite(current)) {
    report.seconds = timer.seconds();
    return report;
  }
  const long non_convex_before = non_convex(quads, quads.params, orientation);

  for (int step = 0; step < max_steps; ++step) {
    const std::vector<Eigen::Vector2d> move =
        poisson_move(quads, area_change_wanted(quads, log_m, orientation), orientation);
    bool accepted = false;
    for (double scale = 1.0; scale > 0.1 && !accepted; scale *= 0.5) {
      QuadMesh trial = quads;
      std::vector<double> trial_rho = node_rho;
      for (int i = 0; i < n; ++i) {
        if (constraints.role[i] == NodeRole::fixed || move[i].squaredNorm() == 0) continue;
        const Eigen::Vector2d target = quads.params[i] + scale * move[i];
        trial.params[i] = constraints.role[i] == NodeRole::boundary ? constraints.project(i, target) : target;
      }
      if (non_convex(trial, trial.params, orientation) > non_convex_before) continue;
      for (int i = 0; i < n; ++i)
        if (trial.params[i] != quads.params[i]) remap_node(trial, trial_rho, i, locator, rho);
      std::vector<double> trial_log_m = log_mass(trial, trial_rho);
      const double trial_spread = spread(trial_log_m);
      if (!(trial_spread < current)) continue;
      quads = std::move(trial), node_rho = std::move(trial_rho), log_m = std::move(trial_log_m);
      current = trial_spread;
      accepted = true;
    }
    if (!accepted) break;
    ++report.steps;
  }
  report.std_after = current;
  report.seconds = timer.seconds();
  return report;
}

}  // namespace otquad
