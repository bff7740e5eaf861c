// Per-quad shape measures (Verdict-style definitions, Knupp 2001 / Stimpson et al. 2007),
// hand-written because no Debian package offers them for our QuadMesh: scaled Jacobian,
// corner angles, edge ratio and warp. A quad's normal is its Newell normal, so no surface
// normal field is needed and a non-planar quad still has a well-defined "up".
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Geometry>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include "core/common/errors.h"
#include "core/quad/quad_mesh.h"

namespace otquad {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
// Edge ratio reported for a quad with a collapsed edge, so summaries stay finite.
constexpr double kMaxEdgeRatio = 1e9;

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * kRadToDeg;
}

}  // namespace

QuadShape measure_quad_shape(const std::array<Eigen::Vector3d, 4>& p) {
  QuadShape m;
  // Newell's normal of a quad equals the cross product of its diagonals (translation-free).
  Eigen::Vector3d normal = (p[2] - p[0]).cross(p[3] - p[1]);
  const double normal_len = normal.norm();
  if (normal_len > 0) normal /= normal_len;

  m.scaled_jacobian = std::numeric_limits<double>::infinity();
  m.min_angle_deg = std::numeric_limits<double>::infinity();
  m.max_angle_deg = -std::numeric_limits<double>::infinity();
  double shortest = std::numeric_limits<double>::infinity(), longest = 0;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d next = p[(k + 1) % 4] - p[k], prev = p[(k + 3) % 4] - p[k];
    const double ln = next.norm(), lp = prev.norm();
    shortest = std::min(shortest, ln);
    longest = std::max(longest, ln);
    const Eigen::Vector3d c = next.cross(prev);
    const double jac = (ln > 0 && lp > 0 && normal_len > 0) ? c.dot(normal) / (ln * lp) : 0.0;
    m.scaled_jacobian = std::min(m.scaled_jacobian, jac);
    // Signed by the quad normal: a reflex (or inverted) corner reads above 180 degrees.
    double angle = (ln > 0 && lp > 0) ? std::atan2(c.dot(normal), next.dot(prev)) * kRadToDeg : 0.0;
    if (angle < 0) angle += 360;
    m.min_angle_deg = std::min(m.min_angle_deg, angle);
    m.max_angle_deg = std::max(m.max_angle_deg, angle);
  }
  m.edge_ratio = shortest > 0 ? std::min(longest / shortest, kMaxEdgeRatio) : kMaxEdgeRatio;

  const Eigen::Vector3d n012 = (p[1] - p[0]).cross(p[2] - p[0]), n023 = (p[2] - p[0]).cross(p[3] - p[0]);
  const Eigen::Vector3d n123 = (p[2] - p[1]).cross(p[3] - p[1]), n130 = (p[3] - p[1]).cross(p[0] - p[1]);
  m.warp_deg = std::max(angle_between(n012, n023), angle_between(n123, n130));
  return m;
}

namespace {

std::vector<std::string> failed_gates(const QuadShape& s) {
  std::vector<std::string> fails;
  if (s.scaled_jacobian <= 0) fails.emplace_back("scaled-jacobian<=0");
  if (s.scaled_jacobian < kGateScaledJacobian) fails.emplace_back("scaled-jacobian<0.3");
  if (s.min_angle_deg < kGateMinAngleDeg) fails.emplace_back("angle<30");
  if (s.max_angle_deg > kGateMaxAngleDeg) fails.emplace_back("angle>150");
  return fails;
}

QuadDefect locate_defect(const QuadMesh& quads, int q, const QuadShape& shape) {
  QuadDefect d;
  d.quad = q;
  d.shape = shape;
  d.has_param = quads.params.size() == quads.nodes.size();
  for (int id : quads.quads[q]) {
    d.centre += quads.nodes[id] / 4.0;
    if (d.has_param) d.param_centre += quads.params[id] / 4.0;
  }
  d.fails = failed_gates(shape);
  return d;
}

}  // namespace

QuadQuality measure_quad_quality(const QuadMesh& quads, int worst_count) {
  if (worst_count < 0)
    throw InputError("bad-worst-count", "measure_quad_quality: worst_count must be >= 0, got " +
                                            std::to_string(worst_count));
  const size_t count = quads.quads.size();
  const int num_nodes = static_cast<int>(quads.nodes.size());
  for (size_t q = 0; q < count; ++q)
    for (int id : quads.quads[q])
      if (id < 0 || id >= num_nodes)
        throw InputError("bad-quad-index", "measure_quad_quality: quad " + std::to_string(q) +
                                               " refers to node " + std::to_string(id) + " of " +
                                               std::to_string(num_nodes));
  std::vector<QuadShape> shapes(count);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 4096), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t q = r.begin(); q != r.end(); ++q) {
      const auto& ids = quads.quads[q];
      shapes[q] = measure_quad_shape({quads.nodes[ids[0]], quads.nodes[ids[1]], quads.nodes[ids[2]],
                                      quads.nodes[ids[3]]});
    }
  });

  QuadQuality quality;
  std::vector<double> jac(count), min_angle(count), max_angle(count), ratio(count), warp(count);
  for (size_t q = 0; q < count; ++q) {
    const QuadShape& s = shapes[q];
    jac[q] = s.scaled_jacobian;
    min_angle[q] = s.min_angle_deg;
    max_angle[q] = s.max_angle_deg;
    ratio[q] = s.edge_ratio;
    warp[q] = s.warp_deg;
    const bool low_angle = s.min_angle_deg < kGateMinAngleDeg, high_angle = s.max_angle_deg > kGateMaxAngleDeg;
    const bool low_sj = s.scaled_jacobian < kGateScaledJacobian;
    quality.non_positive_jacobian += s.scaled_jacobian <= 0;
    quality.below_sj_0_3 += low_sj;
    quality.angle_below_30 += low_angle;
    quality.angle_above_150 += high_angle;
    quality.angle_outside_30_150 += low_angle || high_angle;
    quality.failing_any_gate += low_sj || low_angle || high_angle;
  }

  // Worst first by scaled Jacobian, ties by id: a partial sort of the ids is enough.
  std::vector<int> order(count);
  for (size_t q = 0; q < count; ++q) order[q] = static_cast<int>(q);
  const size_t kept = std::min(count, static_cast<size_t>(worst_count));
  const auto worse = [&](int a, int b) { return jac[a] < jac[b] || (jac[a] == jac[b] && a < b); };
  std::partial_sort(order.begin(), order.begin() + kept, order.end(), worse);
  if (count > 0) quality.worst_quad = *std::min_element(order.begin(), order.end(), worse);
  for (size_t k = 0; k < kept; ++k) quality.worst.push_back(locate_defect(quads, order[k], shapes[order[k]]));

  // Each summary sorts its sample: the sorts dominate, so run them side by side.
  tbb::parallel_invoke([&] { quality.scaled_jacobian = summarize(std::move(jac)); },
                       [&] { quality.min_angle_deg = summarize(std::move(min_angle)); },
                       [&] { quality.max_angle_deg = summarize(std::move(max_angle)); },
                       [&] { quality.edge_ratio = summarize(std::move(ratio)); },
                       [&] { quality.warp_deg = summarize(std::move(warp)); });
  return quality;
}

}  // namespace otquad
