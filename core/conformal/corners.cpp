// Automatic choice of the four rectangle corners (choose_rectangle_corners of rectangle_map.h).
#include <algorithm>
#include <cmath>
#include <numbers>
#include <queue>

#include "core/common/errors.h"
#include "core/conformal/harmonic_fallback.h"
#include "core/conformal/laplacian_system.h"
#include "core/conformal/rectangle_map.h"
#include "core/conformal/triangle_metric.h"
#include "core/mesh/topology.h"

namespace otquad {

namespace {

using conformal_detail::LaplacianSystem;

constexpr int kOffsetTrials = 64;
// A "clear turn": the boundary tangent turns by at least this much within +-L/40 of a vertex
// (a circle turns by 2pi/20 ~ 0.31 there, a rectangle corner by pi/2).
constexpr double kClearTurn = 0.8;
constexpr double kTurnShare = 0.6;  // share of the total positive turning the four must carry

struct BoundaryCurve {
  std::vector<int> loop;
  std::vector<double> turn;  // pi - angle sum (discrete geodesic curvature) per loop vertex
  std::vector<double> arc;   // arc length at each loop vertex from loop[0]
  double length = 0;
};

BoundaryCurve boundary_curve(const TriMesh& mesh) {
  BoundaryCurve c;
  c.loop = boundary_loop(mesh);
  const int n = static_cast<int>(c.loop.size());
  std::vector<double> angle_sum(mesh.num_vertices(), 0.0);
  for (const auto& t : mesh.faces) {
    std::array<double, 3> l;
    for (int k = 0; k < 3; ++k) l[k] = (mesh.positions[t[(k + 1) % 3]] - mesh.positions[t[(k + 2) % 3]]).norm();
    const auto a = conformal_detail::triangle_angles(l);
    for (int k = 0; k < 3; ++k) angle_sum[t[k]] += a.angle[k];
  }
  c.turn.resize(n);
  c.arc.resize(n);
  for (int i = 0; i < n; ++i) {
    c.turn[i] = std::numbers::pi - angle_sum[c.loop[i]];
    if (i > 0) c.arc[i] = c.arc[i - 1] + (mesh.positions[c.loop[i]] - mesh.positions[c.loop[i - 1]]).norm();
  }
  c.length = c.arc.back() + (mesh.positions[c.loop[0]] - mesh.positions[c.loop[n - 1]]).norm();
  return c;
}

double arc_distance(const BoundaryCurve& c, int i, int j) {
  const double d = std::abs(c.arc[i] - c.arc[j]);
  return std::min(d, c.length - d);
}

// Total turn of the boundary within arc distance `radius` of each loop vertex.
std::vector<double> windowed_turn(const BoundaryCurve& c, double radius) {
  const int n = static_cast<int>(c.loop.size());
  std::vector<double> out(n, 0.0);
  for (int i = 0; i < n; ++i) {
    out[i] = c.turn[i];
    for (int step = 1; step < n / 2 + 1; ++step) {
      const int j = (i + step) % n;
      if (arc_distance(c, i, j) > radius) break;
      out[i] += c.turn[j];
    }
    for (int step = 1; step < (n + 1) / 2; ++step) {
      const int j = (i - step + n) % n;
      if (arc_distance(c, i, j) > radius) break;
      out[i] += c.turn[j];
    }
  }
  return out;
}

// Rule 1: four clear turns, pairwise at least L/8 apart. Returns loop indices or nothing.
std::optional<std::array<int, 4>> corners_at_turns(const BoundaryCurve& c) {
  const int n = static_cast<int>(c.loop.size());
  const double radius = c.length / 40;
  const std::vector<double> window = windowed_turn(c, radius);
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return window[a] > window[b]; });
  std::vector<int> picked;
  for (int i : order) {
    if (window[i] < kClearTurn || picked.size() == 4) break;
    bool apart = true;
    for (int p : picked) apart = apart && arc_distance(c, i, p) >= c.length / 8;
    if (!apart) continue;
    // The sharpest single vertex within the window is the corner itself.
    int best = i;
    for (int j = 0; j < n; ++j)
      if (arc_distance(c, i, j) <= radius && c.turn[j] > c.turn[best]) best = j;
    picked.push_back(best);
  }
  if (picked.size() < 4) return std::nullopt;
  // Clear turns carry most of the boundary's turning; on a jagged scan boundary (a face) the
  // positive turning is spread everywhere and the harmonic-measure rule is the better choice.
  double positive = 0, at_picks = 0;
  for (double t : c.turn) positive += std::max(t, 0.0);
  for (int p : picked) at_picks += std::max(window[p], 0.0);
  if (at_picks < kTurnShare * positive) return std::nullopt;
  std::sort(picked.begin(), picked.end());
  if (std::adjacent_find(picked.begin(), picked.end()) != picked.end()) return std::nullopt;
  return std::array<int, 4>{picked[0], picked[1], picked[2], picked[3]};
}

// The interior vertex farthest (Dijkstra over edge lengths) from the boundary.
int central_vertex(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<char>& on_boundary) {
  const int n = mesh.num_vertices();
  std::vector<std::vector<std::pair<int, double>>> adjacency(n);
  for (const auto& [a, b] : topology.edge_vertices) {
    const double l = (mesh.positions[a] - mesh.positions[b]).norm();
    adjacency[a].push_back({b, l});
    adjacency[b].push_back({a, l});
  }
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
  for (int v = 0; v < n; ++v)
    if (on_boundary[v]) dist[v] = 0, queue.push({0.0, v});
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    for (const auto& [w, l] : adjacency[v])
      if (d + l < dist[w]) dist[w] = d + l, queue.push({d + l, w});
  }
  int best = -1;
  for (int v = 0; v < n; ++v)
    if (!on_boundary[v] && (best < 0 || dist[v] > dist[best])) best = v;
  return best;
}

// Rule 2: quarters of harmonic measure seen from the centre, rotated to where the boundary turns
// most. Harmonic measure from p is arc length on the circle after the conformal map of the disk
// that sends p to 0, and four equally spaced circle points bound a square: modulus ~1.
std::array<int, 4> corners_by_harmonic_measure(const TriMesh& mesh, const BoundaryCurve& c) {
  const int n = static_cast<int>(c.loop.size());
  const EdgeTopology topology = build_edge_topology(mesh);
  std::vector<char> on_boundary(mesh.num_vertices(), 0);
  for (int v : c.loop) on_boundary[v] = 1;
  const int centre = central_vertex(mesh, topology, on_boundary);

  std::vector<double> measure(n, 1.0 / n);
  if (centre >= 0) {
    const std::vector<double> w = conformal_detail::clamped_cotan_weights(mesh, topology);
    std::vector<int> column(mesh.num_vertices(), -1);
    int next = 0;
    for (int v = 0; v < mesh.num_vertices(); ++v)
      if (!on_boundary[v]) column[v] = next++;
    LaplacianSystem system(topology.edge_vertices, column);
    system.clear();
    for (size_t e = 0; e < w.size(); ++e) system.add_edge(static_cast<int>(e), w[e]);
    if (system.factorize() >= 0) {
      Eigen::VectorXd rhs = Eigen::VectorXd::Zero(system.size());
      rhs[column[centre]] = 1.0;
      const Eigen::VectorXd g = system.solve(rhs);
      std::vector<double> flux(mesh.num_vertices(), 0.0);
      for (size_t e = 0; e < w.size(); ++e) {
        const auto [a, b] = topology.edge_vertices[e];
        if (on_boundary[a] && !on_boundary[b]) flux[a] += w[e] * g[column[b]];
        if (on_boundary[b] && !on_boundary[a]) flux[b] += w[e] * g[column[a]];
      }
      double total = 0;
      for (int i = 0; i < n; ++i) total += std::max(flux[c.loop[i]], 0.0);
      if (total > 0 && std::isfinite(total))
        for (int i = 0; i < n; ++i) measure[i] = std::max(flux[c.loop[i]], 0.0) / total;
    }
  }
  std::vector<double> position(n);  // cumulative measure at each loop vertex (mid-interval)
  double sum = 0;
  for (int i = 0; i < n; ++i) position[i] = sum + 0.5 * measure[i], sum += measure[i];

  const std::vector<double> sharpness = windowed_turn(c, c.length / 64);
  auto nearest = [&](double t) {
    const auto it = std::lower_bound(position.begin(), position.end(), t);
    int j = static_cast<int>(it - position.begin());
    if (j == n) return n - 1;
    if (j > 0 && t - position[j - 1] < position[j] - t) --j;
    return j;
  };
  std::array<int, 4> best{};
  double best_score = -std::numeric_limits<double>::infinity();
  for (int trial = 0; trial < kOffsetTrials; ++trial) {
    const double t0 = (trial + 0.5) / (4.0 * kOffsetTrials);
    std::array<int, 4> pick;
    for (int k = 0; k < 4; ++k) pick[k] = nearest(t0 + 0.25 * k);
    bool distinct = true;
    for (int k = 0; k < 3; ++k) distinct = distinct && pick[k] < pick[k + 1];
    if (!distinct) continue;
    double score = 0;
    for (int k = 0; k < 4; ++k) score += sharpness[pick[k]];
    if (score > best_score) best_score = score, best = pick;
  }
  if (!std::isfinite(best_score)) best = {0, n / 4, n / 2, (3 * n) / 4};  // degenerate measure
  return best;
}

}  // namespace

std::array<int, 4> choose_rectangle_corners(const TriMesh& mesh, std::string* method) {
  const BoundaryCurve c = boundary_curve(mesh);
  if (c.loop.size() < 4)
    throw InputError("invalid-corners", "the boundary has " + std::to_string(c.loop.size()) +
                                            " vertices; four distinct corners need at least 4");
  std::array<int, 4> at;
  if (auto turns = corners_at_turns(c)) {
    at = *turns;
    if (method) *method = "boundary-turns";
  } else {
    at = corners_by_harmonic_measure(mesh, c);
    if (method) *method = "harmonic-measure";
  }
  return {c.loop[at[0]], c.loop[at[1]], c.loop[at[2]], c.loop[at[3]]};
}

}  // namespace otquad
