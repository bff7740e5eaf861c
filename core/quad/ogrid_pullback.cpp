// O-grid pull-back. Interior nodes need point location (the template is unstructured, so the
// rectangle's rasterisation over grid rows does not apply); boundary nodes use the 1D order of the
// boundary by angle instead, so they land exactly on the boundary polyline, as the rectangle's
// border nodes do.
#include "core/quad/ogrid_pullback.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/common/errors.h"
#include "core/common/timer.h"
#include "core/quad/param_locator.h"

namespace otquad {

namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

double angle_of(const Eigen::Vector2d& p) { return std::atan2(p.y(), p.x()); }

void check_template(const OGridTemplate& grid) {
  const int nn = static_cast<int>(grid.nodes.size());
  if (grid.quads.empty() || grid.boundary_nodes.size() < 3)
    throw InputError("bad-template", "pull_back_ogrid: the template has no quads or fewer than 3 boundary nodes");
  for (int v = 0; v < nn; ++v)
    if (!grid.nodes[v].allFinite())
      throw InputError("bad-template", "pull_back_ogrid: template node " + std::to_string(v) + " is not finite");
  for (size_t q = 0; q < grid.quads.size(); ++q)
    for (int v : grid.quads[q])
      if (v < 0 || v >= nn)
        throw InputError("bad-template", "pull_back_ogrid: template quad " + std::to_string(q) + " refers to node " +
                                             std::to_string(v) + " of " + std::to_string(nn));
  for (int v : grid.boundary_nodes) {
    if (v < 0 || v >= nn)
      throw InputError("bad-template", "pull_back_ogrid: template boundary node " + std::to_string(v) +
                                           " is out of range (" + std::to_string(nn) + " nodes)");
    if (!(std::abs(grid.nodes[v].norm() - 1.0) <= 1e-9))
      throw InputError("bad-template", "pull_back_ogrid: template boundary node " + std::to_string(v) +
                                           " is not on the unit circle (|node| = " +
                                           std::to_string(grid.nodes[v].norm()) + ")");
  }
}

// The boundary's uv angles, unwrapped from its lowest-angle vertex: angles[k] belongs to
// boundary[(first + k) % B], angles[B] = angles[0] + 2 pi closes the loop.
struct BoundaryAngles {
  int first = 0;
  std::vector<double> angles;
};

BoundaryAngles check_boundary(const std::vector<Eigen::Vector2d>& uv, const std::vector<int>& boundary, double radius) {
  const int nb = static_cast<int>(boundary.size()), nv = static_cast<int>(uv.size());
  if (nb < 3)
    throw InputError("bad-boundary", "pull_back_ogrid: the boundary has " + std::to_string(nb) + " vertices (need 3)");
  for (int v : boundary)
    if (v < 0 || v >= nv)
      throw InputError("bad-boundary", "pull_back_ogrid: boundary vertex " + std::to_string(v) + " is out of range (" +
                                           std::to_string(nv) + " vertices)");
  for (int v : boundary)
    if (!(std::abs(uv[v].norm() - radius) <= 1e-9 * radius))
      throw InputError("boundary-off-circle", "pull_back_ogrid: boundary vertex " + std::to_string(v) + " has |uv| = " +
                                                  std::to_string(uv[v].norm()) + ", not the radius " +
                                                  std::to_string(radius));
  BoundaryAngles out;
  for (int i = 1; i < nb; ++i)
    if (angle_of(uv[boundary[i]]) < angle_of(uv[boundary[out.first]])) out.first = i;
  out.angles.resize(nb + 1);
  out.angles[0] = angle_of(uv[boundary[out.first]]);
  for (int k = 1; k <= nb; ++k) {
    const int prev = boundary[(out.first + k - 1) % nb], cur = boundary[(out.first + k) % nb];
    const double step = std::remainder(angle_of(uv[cur]) - angle_of(uv[prev]), kTwoPi);
    if (!(step > 0))
      throw InputError("boundary-order", "pull_back_ogrid: boundary vertex " + std::to_string(cur) +
                                             " does not follow " + std::to_string(prev) +
                                             " counter-clockwise on the circle (angle step " + std::to_string(step) +
                                             ")");
    out.angles[k] = out.angles[k - 1] + step;
  }
  if (!(std::abs(out.angles[nb] - out.angles[0] - kTwoPi) < 1e-6))
    throw InputError("boundary-order", "pull_back_ogrid: the boundary winds " +
                                           std::to_string((out.angles[nb] - out.angles[0]) / kTwoPi) +
                                           " times around the centre, not once");
  out.angles[nb] = out.angles[0] + kTwoPi;  // exact closure for the bracketing search
  return out;
}

}  // namespace

QuadMesh pull_back_ogrid(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv, const std::vector<int>& boundary,
                         const OGridTemplate& grid, double radius, PullbackStats* stats) {
  const Timer timer;
  const ParamLocator locator(mesh, uv);
  QuadMesh out = pull_back_ogrid(locator, boundary, grid, radius, stats);
  if (stats) stats->seconds = timer.seconds();
  return out;
}

QuadMesh pull_back_ogrid(const ParamLocator& locator, const std::vector<int>& boundary, const OGridTemplate& grid,
                         double radius, PullbackStats* stats) {
  const Timer timer;
  const TriMesh& mesh = locator.mesh();
  const std::vector<Eigen::Vector2d>& uv = locator.uv();
  if (!(radius > 0) || !std::isfinite(radius))
    throw InputError("bad-radius", "pull_back_ogrid: radius must be positive and finite, got " + std::to_string(radius));
  check_template(grid);
  const BoundaryAngles ring = check_boundary(uv, boundary, radius);
  const int nb = static_cast<int>(boundary.size());
  const size_t num_nodes = grid.nodes.size();

  QuadMesh out;
  out.params.resize(num_nodes);
  for (size_t v = 0; v < num_nodes; ++v) out.params[v] = radius * grid.nodes[v];
  out.nodes.resize(num_nodes);
  out.node_triangle.assign(num_nodes, -1);
  std::vector<char> on_boundary(num_nodes, 0);
  for (int v : grid.boundary_nodes) on_boundary[v] = 1;

  std::atomic<int> outside{0};
  tbb::parallel_for(tbb::blocked_range<size_t>(0, num_nodes, 256), [&](const tbb::blocked_range<size_t>& r) {
    int missed = 0;
    for (size_t v = r.begin(); v != r.end(); ++v) {
      if (on_boundary[v]) continue;
      const ParamLocation where = locator.locate(out.params[v]);
      missed += !where.inside;
      out.node_triangle[v] = where.triangle;
      out.nodes[v] = locator.surface_point(where);
    }
    outside += missed;
  });

  for (int v : grid.boundary_nodes) {
    double theta = angle_of(grid.nodes[v]);
    // Into [angles[0], angles[0] + 2 pi): both angles come from atan2, so one turn at most.
    if (theta < ring.angles[0]) theta += kTwoPi;
    if (theta >= ring.angles[nb]) theta -= kTwoPi;
    const size_t hit = std::upper_bound(ring.angles.begin(), ring.angles.end(), theta) - ring.angles.begin();
    const int k = std::clamp(static_cast<int>(hit), 1, nb) - 1;
    const int a = boundary[(ring.first + k) % nb], b = boundary[(ring.first + k + 1) % nb];
    const double t = std::clamp((theta - ring.angles[k]) / (ring.angles[k + 1] - ring.angles[k]), 0.0, 1.0);
    out.nodes[v] = (1 - t) * mesh.positions[a] + t * mesh.positions[b];
    out.node_triangle[v] = locator.locate((1 - t) * uv[a] + t * uv[b]).triangle;
  }

  // uv preserves the input orientation when the boundary runs counter-clockwise in loop order;
  // should most triangles be clockwise in uv anyway, reverse so quads still match the surface.
  long positive = 0, negative = 0;
  for (const auto& f : mesh.faces) {
    const Eigen::Vector2d e1 = uv[f[1]] - uv[f[0]], e2 = uv[f[2]] - uv[f[0]];
    const double orient = e1.x() * e2.y() - e1.y() * e2.x();
    positive += orient > 0;
    negative += orient < 0;
  }
  out.quads = grid.quads;
  if (negative > positive)
    for (auto& q : out.quads) q = {q[0], q[3], q[2], q[1]};
  out.nx = out.ny = 0;
  if (stats) {
    stats->nodes_outside = outside.load();
    stats->seconds = timer.seconds();
  }
  return out;
}

}  // namespace otquad
