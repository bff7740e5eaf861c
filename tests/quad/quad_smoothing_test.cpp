#include <algorithm>
#include <cmath>

#include <doctest/doctest.h>

#include "core/common/errors.h"
#include "core/quad/ogrid.h"
#include "core/quad/ogrid_pullback.h"
#include "core/quad/param_locator.h"
#include "core/quad/quad_smoothing.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;

namespace {

// A flat unit-square mesh whose parameterisation is the identity but whose 3D positions are
// swirled about `centre`: each circle of radius r turns by theta0 exp(-r^2 / sigma^2). A swirl
// is area preserving and bijective, like the shear OT leaves behind, so it folds the pulled-back
// grid without folding the map, and it can be undone without changing parameter areas much.
struct SwirlCase {
  TriMesh mesh;
  std::vector<Eigen::Vector2d> uv;
  Box2 domain{{0, 0}, {1, 1}};
};

SwirlCase make_swirl(const Eigen::Vector2d& centre, double theta0, double sigma, int resolution = 80) {
  SwirlCase c;
  c.mesh = testing::grid_mesh(resolution, resolution, 1.0, 1.0);
  for (auto& p : c.mesh.positions) {
    const Eigen::Vector2d u(p.x(), p.y());
    c.uv.push_back(u);
    const Eigen::Vector2d d = u - centre;
    const double t = theta0 * std::exp(-d.squaredNorm() / (sigma * sigma));
    const Eigen::Vector2d r(std::cos(t) * d.x() - std::sin(t) * d.y(), std::sin(t) * d.x() + std::cos(t) * d.y());
    p = Eigen::Vector3d(centre.x() + r.x(), centre.y() + r.y(), 0.05 * std::sin(3 * u.x()) * std::cos(2 * u.y()));
  }
  return c;
}

// The regular n x n grid on the unit square, each node the PL image of its parameter.
QuadMesh grid_quads(const ParamLocator& locator, int n) {
  QuadMesh q;
  q.nx = q.ny = n;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector2d p(i == n ? 1.0 : double(i) / n, j == n ? 1.0 : double(j) / n);
      const ParamLocation where = locator.locate(p);
      q.params.push_back(p);
      q.nodes.push_back(locator.surface_point(where));
      q.node_triangle.push_back(where.triangle);
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int v = j * (n + 1) + i;
      q.quads.push_back({v, v + 1, v + n + 2, v + n + 1});
    }
  return q;
}

double polygon_area(const QuadMesh& q, int f) {
  double a = 0;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d &p = q.params[q.quads[f][k]], &r = q.params[q.quads[f][(k + 1) % 4]];
    a += p.x() * r.y() - p.y() * r.x();
  }
  return 0.5 * a;
}

// Every node is the PL image of its parameter, in its node_triangle; border nodes on the border.
void check_on_surface(const QuadMesh& q, const ParamLocator& locator, const NodeConstraints& c) {
  int off = 0, off_boundary = 0;
  for (size_t n = 0; n < q.nodes.size(); ++n) {
    const ParamLocation where = locator.locate(q.params[n]);
    if ((locator.surface_point(where) - q.nodes[n]).norm() > 1e-12) ++off;
    const Eigen::Vector2d& p = q.params[n];
    const bool on_border = p.x() == 0 || p.x() == 1 || p.y() == 0 || p.y() == 1;
    if ((c.role[n] != NodeRole::free) != on_border) ++off_boundary;
  }
  CHECK(off == 0);
  CHECK(off_boundary == 0);
}

}  // namespace

TEST_CASE("smooth_quads: repairs the quads a swirl folds, keeping parameter areas within the bound") {
  const SwirlCase s = make_swirl({0.5, 0.5}, 2.5, 0.12);
  const ParamLocator locator(s.mesh, s.uv);
  QuadMesh q = grid_quads(locator, 16);
  const QuadMesh start = q;
  const NodeConstraints c = rectangle_constraints(q, s.domain);
  const QuadGateSummary before = summarize_gates(q);
  REQUIRE(before.non_positive_jacobian > 0);  // the premise: the swirl does fold quads

  QuadSmoothingOptions options;
  const QuadSmoothingReport r = smooth_quads(q, locator, c, options);
  MESSAGE("folded " << before.non_positive_jacobian << " -> " << r.after.non_positive_jacobian << ", min SJ "
                    << before.min_scaled_jacobian << " -> " << r.after.min_scaled_jacobian << ", angle gate "
                    << before.angle_outside_30_150 << " -> " << r.after.angle_outside_30_150 << ", moved "
                    << r.nodes_moved << ", max dA/A " << r.max_area_change << ", rounds " << r.rounds);
  CHECK(r.before.non_positive_jacobian == before.non_positive_jacobian);
  CHECK(r.after.non_positive_jacobian == 0);
  CHECK(r.after.min_scaled_jacobian >= kGateScaledJacobian);
  CHECK(r.after.angle_outside_30_150 == 0);
  CHECK(r.nodes_moved > 0);
  CHECK(r.nodes_off_surface == 0);
  // The report agrees with an independent measurement.
  CHECK(summarize_gates(q).min_scaled_jacobian == r.after.min_scaled_jacobian);

  double worst_change = 0;
  for (int f = 0; f < static_cast<int>(q.quads.size()); ++f)
    worst_change = std::max(worst_change, std::abs(polygon_area(q, f) / polygon_area(start, f) - 1));
  CHECK(worst_change <= options.max_area_change + 1e-12);
  CHECK(worst_change == doctest::Approx(r.max_area_change));
  check_on_surface(q, locator, c);
  for (size_t n = 0; n < q.nodes.size(); ++n)
    if (c.role[n] == NodeRole::fixed) CHECK(q.params[n] == start.params[n]);
  // Local: only nodes a few rings from a quad below target move (the set of such quads may grow
  // while the pass runs, hence twice max_ring).
  std::vector<std::array<int, 2>> below;
  for (size_t f = 0; f < start.quads.size(); ++f) {
    const auto& ids = start.quads[f];
    if (gate_score(measure_quad_shape({start.nodes[ids[0]], start.nodes[ids[1]], start.nodes[ids[2]],
                                       start.nodes[ids[3]]})) < 1 + options.score_margin)
      below.push_back({static_cast<int>(f) % 16, static_cast<int>(f) / 16});
  }
  REQUIRE(!below.empty());
  int far_moved = 0;
  for (int n = 0; n < static_cast<int>(q.nodes.size()); ++n) {
    if (q.params[n] == start.params[n]) continue;
    const int i = n % 17, j = n / 17;
    int nearest = 1 << 20;
    for (const auto& [bi, bj] : below)
      nearest = std::min(nearest, std::max(std::max(bi - i, i - bi - 1), std::max(bj - j, j - bj - 1)));
    far_moved += nearest > 2 * options.max_ring;
  }
  CHECK(far_moved == 0);
  CHECK(r.nodes_moved < static_cast<long>(q.nodes.size()) / 2);
}

TEST_CASE("smooth_quads: fold repair alone unfolds the swirl's quads within the area bound") {
  const SwirlCase s = make_swirl({0.5, 0.5}, 2.5, 0.12);
  const ParamLocator locator(s.mesh, s.uv);
  QuadMesh q = grid_quads(locator, 16);
  const NodeConstraints c = rectangle_constraints(q, s.domain);
  const QuadGateSummary before = summarize_gates(q);
  REQUIRE(before.non_positive_jacobian > 0);

  QuadSmoothingOptions options;
  options.max_rounds = 0;  // no energy rounds: only the max-min fold repair moves nodes
  const QuadSmoothingReport r = smooth_quads(q, locator, c, options);
  MESSAGE("fold repair only: folded " << before.non_positive_jacobian << " -> " << r.after.non_positive_jacobian
                                      << ", min SJ " << before.min_scaled_jacobian << " -> "
                                      << r.after.min_scaled_jacobian << ", moved " << r.nodes_moved);
  CHECK(r.rounds == 0);
  CHECK(r.after.non_positive_jacobian == 0);
  CHECK(r.after.min_scaled_jacobian > before.min_scaled_jacobian);
  CHECK(r.nodes_moved > 0);
  CHECK(r.max_area_change <= options.max_area_change + 1e-12);
  check_on_surface(q, locator, c);
}

TEST_CASE("smooth_quads: boundary nodes slide along their side and corners stay fixed") {
  // A swirl centred on the bottom side folds quads that touch the border.
  const SwirlCase s = make_swirl({0.5, 0.0}, 2.0, 0.12);
  const ParamLocator locator(s.mesh, s.uv);
  QuadMesh q = grid_quads(locator, 16);
  const QuadMesh start = q;
  const NodeConstraints c = rectangle_constraints(q, s.domain);
  int fixed = 0;
  for (NodeRole role : c.role) fixed += role == NodeRole::fixed;
  CHECK(fixed == 4);
  const QuadGateSummary before = summarize_gates(q);
  REQUIRE(before.failing_any > 0);
  const QuadSmoothingReport r = smooth_quads(q, locator, c);
  MESSAGE("failing " << before.failing_any << " -> " << r.after.failing_any << ", min SJ "
                     << before.min_scaled_jacobian << " -> " << r.after.min_scaled_jacobian);
  CHECK(r.after.failing_any < before.failing_any);
  CHECK(r.after.min_scaled_jacobian > before.min_scaled_jacobian);
  int slid = 0;
  for (size_t n = 0; n < q.nodes.size(); ++n) {
    if (c.role[n] != NodeRole::boundary) continue;
    // The side's coordinate is kept exactly; the node may slide along it.
    const Eigen::Vector2d &a = start.params[n], &b = q.params[n];
    if (a.y() == 0) CHECK(b.y() == 0);
    if (a.x() == 1) CHECK(b.x() == 1);
    slid += a != b;
  }
  CHECK(slid > 0);
  check_on_surface(q, locator, c);
}

TEST_CASE("smooth_quads: an already good mesh is left alone") {
  const SwirlCase s = make_swirl({0.5, 0.5}, 0.3, 0.3);
  const ParamLocator locator(s.mesh, s.uv);
  QuadMesh q = grid_quads(locator, 12);
  const QuadMesh start = q;
  REQUIRE(summarize_gates(q).failing_any == 0);
  const QuadSmoothingReport r = smooth_quads(q, locator, rectangle_constraints(q, s.domain));
  CHECK(r.nodes_moved == 0);
  CHECK(r.max_area_change == 0);
  CHECK(q.params == start.params);
  CHECK(q.nodes == start.nodes);
}

TEST_CASE("smooth_quads: a disk's boundary nodes stay on the circle") {
  const NodeConstraints c = disk_constraints(
      [] {
        QuadMesh q;
        q.nodes.resize(4);
        q.params = {{-0.5, -0.5}, {0.5, -0.5}, {0.5, 0.5}, {-0.5, 0.5}};
        q.quads = {{0, 1, 2, 3}};
        return q;
      }(),
      {0, 0}, 2.0, {3});
  CHECK(c.role[0] == NodeRole::boundary);
  CHECK(c.role[3] == NodeRole::fixed);
  const Eigen::Vector2d p = c.project(0, {3.0, 4.0});
  CHECK(p.norm() == doctest::Approx(2.0));
  CHECK(p.x() == doctest::Approx(1.2));
}

TEST_CASE("smooth_quads: bad input is refused with a specific error") {
  const SwirlCase s = make_swirl({0.5, 0.5}, 0.3, 0.3, 8);
  const ParamLocator locator(s.mesh, s.uv);
  QuadMesh q = grid_quads(locator, 4);
  NodeConstraints c = rectangle_constraints(q, s.domain);
  auto code_of = [&](QuadMesh m, const NodeConstraints& cc, QuadSmoothingOptions o = {}) {
    try {
      smooth_quads(m, locator, cc, o);
    } catch (const InputError& e) {
      return std::string(e.code());
    }
    return std::string("none");
  };
  NodeConstraints short_roles = c;
  short_roles.role.pop_back();
  CHECK(code_of(q, short_roles) == "constraints-size");
  NodeConstraints no_projection = c;
  no_projection.project = nullptr;
  CHECK(code_of(q, no_projection) == "no-projection");
  QuadSmoothingOptions bad;
  bad.max_area_change = 0;
  CHECK(code_of(q, c, bad) == "bad-options");
  QuadMesh broken = q;
  broken.quads[0][2] = 999;
  CHECK(code_of(broken, c) == "bad-quad-index");
  QuadMesh nan = q;
  nan.params[5].x() = std::nan("");
  CHECK(code_of(nan, c) == "params-not-finite");
  CHECK(code_of(q, c) == "none");
}

TEST_CASE("smooth_quads: the O-grid layout on a disk, boundary nodes sliding on the circle") {
  TriMesh mesh = testing::disk_mesh(40);
  std::vector<Eigen::Vector2d> uv;
  std::vector<std::pair<double, int>> rim;
  const Eigen::Vector2d centre(0.3, 0.2);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    Eigen::Vector3d& p = mesh.positions[v];
    const Eigen::Vector2d u(p.x(), p.y());
    uv.push_back(u);
    if (std::abs(u.norm() - 1) < 1e-9) rim.emplace_back(std::atan2(u.y(), u.x()), v);
    const Eigen::Vector2d d = u - centre;
    const double t = 2.5 * std::exp(-d.squaredNorm() / (0.15 * 0.15));
    p = Eigen::Vector3d(centre.x() + std::cos(t) * d.x() - std::sin(t) * d.y(),
                        centre.y() + std::sin(t) * d.x() + std::cos(t) * d.y(), 0);
  }
  std::sort(rim.begin(), rim.end());
  std::vector<int> boundary;
  for (const auto& [angle, v] : rim) boundary.push_back(v);
  const auto [n, m] = ogrid_resolution(600);
  QuadMesh q = pull_back_ogrid(mesh, uv, boundary, make_ogrid(n, m));
  const QuadMesh start = q;
  const ParamLocator locator(mesh, uv);
  const NodeConstraints c = disk_constraints(q);
  const QuadGateSummary before = summarize_gates(q);
  REQUIRE(before.non_positive_jacobian > 0);
  QuadSmoothingOptions options;
  const QuadSmoothingReport r = smooth_quads(q, locator, c, options);
  MESSAGE("O-grid " << n << " x " << m << ": folded " << before.non_positive_jacobian << " -> "
                    << r.after.non_positive_jacobian << ", failing " << before.failing_any << " -> " << r.after.failing_any
                    << ", min SJ " << before.min_scaled_jacobian << " -> " << r.after.min_scaled_jacobian);
  CHECK(r.after.non_positive_jacobian == 0);
  CHECK(r.after.failing_any < before.failing_any);
  CHECK(r.max_area_change <= options.max_area_change + 1e-12);
  int moved = 0;
  for (size_t k = 0; k < q.nodes.size(); ++k) {
    if (c.role[k] == NodeRole::boundary) CHECK(q.params[k].norm() == doctest::Approx(1.0).epsilon(1e-12));
    if (q.params[k] == start.params[k]) continue;
    ++moved;
    CHECK((locator.surface_point(locator.locate(q.params[k])) - q.nodes[k]).norm() < 1e-12);
  }
  CHECK(moved == r.nodes_moved);
}
