// Automatic choice of the four rectangle corners (choose_rectangle_corners of rectangle_map.h).
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>
#include <optional>
#include <queue>

#include <Eigen/Geometry>

#include "core/common/errors.h"
#include "core/conformal/cetm_newton.h"
#include "core/conformal/corner_choice.h"
#include "core/conformal/harmonic_fallback.h"
#include "core/conformal/laplacian_system.h"
#include "core/conformal/rectangle_map.h"
#include "core/conformal/triangle_metric.h"
#include "core/mesh/topology.h"

namespace otquad {

namespace {

using conformal_detail::LaplacianSystem;

constexpr int kOffsetTrials = 64;
// Rule 2: each corner may move this far (harmonic measure, a quarter is 0.25) from its quarter
// point, to one of the few best spots there (angle closest to 90 degrees); the modulus may not
// leave [1/kMaxModulus, kMaxModulus], and each unit of |log modulus| costs as much as
// kLogModulusCost degrees of corner angle.
// Tuned on the shared face-like meshes (bench_corners): a wider window or a cheaper modulus gains
// only ~3 degrees on alex_face_21k at the price of modulus ~1.5.
constexpr double kCornerWindow = 0.1;
constexpr int kCandidatesPerCorner = 8;
constexpr double kMaxModulus = 2.0;
constexpr double kLogModulusCost = 20.0;
constexpr double kMeanAngleWeight = 0.25;
// A "clear turn": the boundary tangent turns by at least this much within +-L/40 of a vertex
// (a circle turns by 2pi/20 ~ 0.31 there, a rectangle corner by pi/2).
constexpr double kClearTurn = 0.8;
constexpr double kTurnShare = 0.6;  // share of the total positive turning the four must carry

struct BoundaryCurve {
  std::vector<int> loop;
  std::vector<double> turn;  // pi - angle sum (discrete geodesic curvature) per loop vertex
  std::vector<double> arc;   // arc length at each loop vertex from loop[0]
  std::vector<double> edge;  // length of the boundary edge loop[i] -> loop[i + 1]
  std::vector<Eigen::Vector3d> normal;  // per loop vertex, sum of its faces' (2 x area) normals
  std::vector<int> index;    // per mesh vertex, its loop index or -1
  double length = 0;
};

// `with_turn`: also the turn per vertex (a pass over all faces' angles).
BoundaryCurve boundary_curve(const TriMesh& mesh, bool with_turn) {
  BoundaryCurve c;
  c.loop = boundary_loop(mesh);
  const int n = static_cast<int>(c.loop.size());
  if (n == 0) return c;
  c.index.assign(mesh.num_vertices(), -1);
  for (int i = 0; i < n; ++i) c.index[c.loop[i]] = i;
  // Only the faces at the boundary matter (a pass over all faces' angles cost ~0.1 s at 221k
  // vertices on the corner choice's critical path); per loop vertex, in face order as before.
  std::vector<double> angle_sum(n, with_turn ? 0.0 : std::numbers::pi);
  c.normal.assign(n, Eigen::Vector3d::Zero());
  for (const auto& t : mesh.faces) {
    if (c.index[t[0]] < 0 && c.index[t[1]] < 0 && c.index[t[2]] < 0) continue;
    const Eigen::Vector3d normal =
        (mesh.positions[t[1]] - mesh.positions[t[0]]).cross(mesh.positions[t[2]] - mesh.positions[t[0]]);
    for (int v : t)
      if (c.index[v] >= 0) c.normal[c.index[v]] += normal;
    if (!with_turn) continue;
    std::array<double, 3> l;
    for (int k = 0; k < 3; ++k) l[k] = (mesh.positions[t[(k + 1) % 3]] - mesh.positions[t[(k + 2) % 3]]).norm();
    const auto a = conformal_detail::triangle_angles(l);
    for (int k = 0; k < 3; ++k)
      if (c.index[t[k]] >= 0) angle_sum[c.index[t[k]]] += a.angle[k];
  }
  c.turn.resize(n);
  c.arc.resize(n);
  c.edge.resize(n);
  for (int i = 0; i < n; ++i) {
    c.turn[i] = std::numbers::pi - angle_sum[i];
    c.edge[i] = (mesh.positions[c.loop[(i + 1) % n]] - mesh.positions[c.loop[i]]).norm();
    if (i > 0) c.arc[i] = c.arc[i - 1] + c.edge[i - 1];
  }
  c.length = c.arc.back() + c.edge.back();
  return c;
}

// The boundary point `arc` (> 0) along the loop from loop vertex i, forwards or backwards; adds
// the normals of the loop vertices passed on the way to `normal`.
Eigen::Vector3d point_along(const TriMesh& mesh, const BoundaryCurve& c, int i, double arc, bool forward,
                            Eigen::Vector3d& normal) {
  const int n = static_cast<int>(c.loop.size());
  arc = std::min(arc, 0.25 * c.length);  // a quarter of the boundary at most: corners are apart
  int j = i;
  for (int step = 0; step < n; ++step) {
    const int next = forward ? (j + 1) % n : (j + n - 1) % n;
    const double edge = forward ? c.edge[j] : c.edge[next];
    if (edge >= arc) {
      const double t = edge > 0 ? arc / edge : 0.0;
      return (1 - t) * mesh.positions[c.loop[j]] + t * mesh.positions[c.loop[next]];
    }
    arc -= edge;
    j = next;
    normal += c.normal[j];
  }
  return mesh.positions[c.loop[j]];
}

// boundary_corner_angle_deg at loop vertex i.
double corner_angle(const TriMesh& mesh, const BoundaryCurve& c, int i, double arc) {
  Eigen::Vector3d normal = c.normal[i];
  const Eigen::Vector3d p = mesh.positions[c.loop[i]];
  const Eigen::Vector3d a = point_along(mesh, c, i, arc, true, normal) - p;
  const Eigen::Vector3d b = point_along(mesh, c, i, arc, false, normal) - p;
  // The surface lies left of the loop's direction: its angle turns from the forward chord a
  // counter-clockwise (about the normal) to the backward chord b. Components along the normal are
  // dropped, i.e. the chords are projected onto the tangent plane.
  const double norm = normal.norm();
  const Eigen::Vector3d nrm = norm > 0 ? Eigen::Vector3d(normal / norm) : Eigen::Vector3d::Zero();
  const double sine = nrm.dot(a.cross(b));
  const double cosine = a.dot(b) - a.dot(nrm) * b.dot(nrm);
  double angle = std::atan2(sine, cosine);
  if (angle < 0) angle += 2 * std::numbers::pi;
  return angle * 180 / std::numbers::pi;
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

// Rule 1: four clear turns, pairwise at least L/8 apart, carrying most of the boundary's turning.
// `search` gets loop indices.
ClearCorners corners_at_turns(const BoundaryCurve& c) {
  ClearCorners search;
  const int n = static_cast<int>(c.loop.size());
  const double radius = c.length / 40;
  const std::vector<double> window = windowed_turn(c, radius);
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return window[a] > window[b]; });
  std::vector<int> picked;
  for (int i : order) {
    if (window[i] < kClearTurn) break;
    bool apart = true;
    for (int p : picked) apart = apart && arc_distance(c, i, p) >= c.length / 8;
    if (!apart) continue;
    ++search.clear_turns;
    if (picked.size() == 4) continue;  // counted, not kept: a fifth clear turn
    // The sharpest single vertex within the window is the corner itself.
    int best = i;
    for (int j = 0; j < n; ++j)
      if (arc_distance(c, i, j) <= radius && c.turn[j] > c.turn[best]) best = j;
    picked.push_back(best);
  }
  // Clear turns carry most of the boundary's turning; on a jagged scan boundary (a face) the
  // positive turning is spread everywhere and the harmonic-measure rule is the better choice.
  double positive = 0, at_picks = 0;
  for (double t : c.turn) positive += std::max(t, 0.0);
  for (int p : picked) at_picks += std::max(window[p], 0.0);
  search.turn_share = positive > 0 ? at_picks / positive : 0.0;
  if (picked.size() < 4 || search.turn_share < kTurnShare) return search;
  std::sort(picked.begin(), picked.end());
  if (std::adjacent_find(picked.begin(), picked.end()) != picked.end()) return search;
  search.corners = std::array<int, 4>{picked[0], picked[1], picked[2], picked[3]};
  return search;
}

// The interior vertex farthest (Dijkstra over edge lengths) from the boundary.
int central_vertex(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<char>& on_boundary) {
  const int n = mesh.num_vertices();
  // Adjacency in compressed rows: one allocation instead of one per vertex.
  std::vector<int> start(n + 1, 0);
  for (const auto& [a, b] : topology.edge_vertices) ++start[a + 1], ++start[b + 1];
  for (int v = 0; v < n; ++v) start[v + 1] += start[v];
  std::vector<std::pair<int, double>> adjacency(start[n]);
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (const auto& [a, b] : topology.edge_vertices) {
    const double l = (mesh.positions[a] - mesh.positions[b]).norm();
    adjacency[fill[a]++] = {b, l};
    adjacency[fill[b]++] = {a, l};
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
    for (int k = start[v]; k < start[v + 1]; ++k) {
      const auto [w, l] = adjacency[k];
      if (d + l < dist[w]) dist[w] = d + l, queue.push({d + l, w});
    }
  }
  int best = -1;
  for (int v = 0; v < n; ++v)
    if (!on_boundary[v] && (best < 0 || dist[v] > dist[best])) best = v;
  return best;
}

// The Dirichlet problem of the harmonic measure seen from the surface's centre, set up in a
// system (see harmonic_positions) but not yet factorized: setting it up needs passes over the
// mesh only, which map_to_rectangle runs while the other core still prepares Newton's Hessian.
struct HarmonicMeasureProblem {
  std::vector<char> on_boundary;  // per mesh vertex
  int centre = -1;
  std::vector<double> weights;    // per edge; empty when there is no free interior centre
};

HarmonicMeasureProblem harmonic_measure_problem(const TriMesh& mesh, const EdgeTopology& topology,
                                                LaplacianSystem& system, const BoundaryCurve& c) {
  HarmonicMeasureProblem problem;
  problem.on_boundary.assign(mesh.num_vertices(), 0);
  for (int v : c.loop) problem.on_boundary[v] = 1;
  problem.centre = central_vertex(mesh, topology, problem.on_boundary);
  if (problem.centre < 0 || system.column()[problem.centre] < 0) return problem;
  // The Green's function of the centre, zero on the boundary; its flux into each boundary vertex
  // is the harmonic measure there. The boundary is held at zero by a penalty on its diagonal (a
  // relative 1e-10 of the flux stays there), which keeps Newton's sparsity pattern.
  problem.weights = conformal_detail::clamped_cotan_weights(mesh, topology);
  const std::vector<double>& w = problem.weights;
  system.clear();
  double largest = 0;
  for (size_t e = 0; e < w.size(); ++e) system.add_edge(static_cast<int>(e), w[e]), largest = std::max(largest, w[e]);
  for (int v : c.loop) system.add_diagonal(v, 1e10 * largest);
  return problem;
}

// Per loop vertex, the harmonic measure of the boundary seen from the centre, accumulated along the
// loop (mid-interval: position[i] is the measure before loop vertex i plus half its own), in [0, 1).
// Harmonic measure from p is arc length on the circle after the conformal map of the disk that
// sends p to 0 (divided by 2 pi). Uniform when `problem` has no centre or the factorization fails.
std::vector<double> harmonic_positions(const HarmonicMeasureProblem& problem, const EdgeTopology& topology,
                                       LaplacianSystem& system, const BoundaryCurve& c) {
  const int n = static_cast<int>(c.loop.size());
  std::vector<double> measure(n, 1.0 / n);
  const auto& column = system.column();
  const std::vector<double>& w = problem.weights;
  const std::vector<char>& on_boundary = problem.on_boundary;
  if (!w.empty() && system.factorize() >= 0) {
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(system.size());
    rhs[column[problem.centre]] = 1.0;
    const Eigen::VectorXd g = system.solve(rhs);
    std::vector<double> flux(n, 0.0);
    for (size_t e = 0; e < w.size(); ++e) {
      const auto [a, b] = topology.edge_vertices[e];
      if (on_boundary[a] && !on_boundary[b]) flux[c.index[a]] += w[e] * g[column[b]];
      if (on_boundary[b] && !on_boundary[a]) flux[c.index[b]] += w[e] * g[column[a]];
    }
    double total = 0;
    for (int i = 0; i < n; ++i) total += std::max(flux[i], 0.0);
    if (total > 0 && std::isfinite(total))
      for (int i = 0; i < n; ++i) measure[i] = std::max(flux[i], 0.0) / total;
  }
  std::vector<double> position(n);
  double sum = 0;
  for (int i = 0; i < n; ++i) position[i] = sum + 0.5 * measure[i], sum += measure[i];
  return position;
}

// Circular distance of two harmonic-measure positions in [0, 1).
double circular_gap(double a, double b) {
  const double d = std::abs(a - b);
  return std::min(d, 1.0 - d);
}

// W / H of the conformal rectangle whose corners sit at harmonic-measure positions t (in order).
double quadrilateral_modulus(const std::array<double, 4>& t) {
  std::array<std::complex<double>, 4> z;
  for (int k = 0; k < 4; ++k) z[k] = std::polar(1.0, 2.0 * std::numbers::pi * t[k]);
  // Cross ratio of the four circle points (Moebius invariant); the rectangle with that cross ratio
  // has W / H = K(sqrt(lambda)) / K(sqrt(1 - lambda)) (K the complete elliptic integral).
  const double lambda = std::abs(z[0] - z[1]) * std::abs(z[2] - z[3]) / (std::abs(z[0] - z[2]) * std::abs(z[1] - z[3]));
  const double l = std::clamp(lambda, 1e-12, 1.0 - 1e-12);
  return std::comp_ellint_1(std::sqrt(l)) / std::comp_ellint_1(std::sqrt(1.0 - l));
}

// Rule 2 (see choose_rectangle_corners): returns loop indices and describes the choice.
// `position`: harmonic_positions.
std::array<int, 4> corners_by_harmonic_measure(const TriMesh& mesh, const BoundaryCurve& c,
                                               const std::vector<double>& position, double scale,
                                               std::string* detail) {
  const int n = static_cast<int>(c.loop.size());
  // The corner quad's angle follows the boundary angle at one to two quad edges (see bench_corners):
  // per loop vertex, the one of the two farther from 90 degrees, and that distance.
  std::vector<double> angle(n), badness(n);
  for (int i = 0; i < n; ++i) {
    const double a1 = corner_angle(mesh, c, i, scale), a2 = corner_angle(mesh, c, i, 2 * scale);
    angle[i] = std::abs(a1 - 90) > std::abs(a2 - 90) ? a1 : a2;
    badness[i] = std::max(std::abs(a1 - 90), std::abs(a2 - 90));
  }

  // Per window, a few candidates: the best local minima of the badness, and the quarter point itself.
  auto candidates_near = [&](double anchor) {
    std::vector<int> in_window;
    int nearest = -1;
    for (int i = 0; i < n; ++i) {
      const double gap = circular_gap(position[i], anchor);
      if (gap <= kCornerWindow) in_window.push_back(i);
      if (nearest < 0 || gap < circular_gap(position[nearest], anchor)) nearest = i;
    }
    std::vector<int> minima;
    for (size_t k = 0; k < in_window.size(); ++k) {
      const int i = in_window[k];
      const int prev = (i + n - 1) % n, next = (i + 1) % n;
      if (badness[i] <= badness[prev] && badness[i] <= badness[next]) minima.push_back(i);
    }
    std::sort(minima.begin(), minima.end(), [&](int a, int b) { return badness[a] < badness[b]; });
    if (minima.size() > static_cast<size_t>(kCandidatesPerCorner)) minima.resize(kCandidatesPerCorner);
    if (std::find(minima.begin(), minima.end(), nearest) == minima.end()) minima.push_back(nearest);
    return minima;
  };

  std::array<int, 4> best{0, n / 4, n / 2, (3 * n) / 4};
  double best_cost = std::numeric_limits<double>::infinity();
  std::array<std::vector<int>, 4> cand, previous;
  for (int trial = 0; trial < kOffsetTrials; ++trial) {
    const double t0 = (trial + 0.5) / (4.0 * kOffsetTrials);
    for (int k = 0; k < 4; ++k) cand[k] = candidates_near(t0 + 0.25 * k);
    if (cand == previous) continue;  // small rotations often keep the same candidates
    previous = cand;
    for (int a : cand[0])
      for (int b : cand[1])
        for (int d : cand[2])
          for (int e : cand[3]) {
            const std::array<int, 4> pick{a, b, d, e};
            // Loop order (any rotation) with four distinct vertices.
            int descents = 0;
            for (int k = 0; k < 4; ++k) descents += pick[(k + 1) % 4] <= pick[k];
            if (descents != 1) continue;
            double worst = 0, sum = 0;
            for (int i : pick) worst = std::max(worst, badness[i]), sum += badness[i];
            const double angle_cost = worst + kMeanAngleWeight * 0.25 * sum;
            if (angle_cost >= best_cost) continue;  // the modulus only adds (and its elliptic integrals cost)
            const double modulus =
                quadrilateral_modulus({position[a], position[b], position[d], position[e]});
            const double log_modulus = std::abs(std::log(modulus));
            if (!(log_modulus <= std::log(kMaxModulus))) continue;
            const double cost = angle_cost + kLogModulusCost * log_modulus;
            if (cost < best_cost) best_cost = cost, best = pick;
          }
  }
  std::sort(best.begin(), best.end());
  if (detail) {
    int worst = best[0];
    for (int i : best)
      if (badness[i] > badness[worst]) worst = i;
    const double modulus =
        quadrilateral_modulus({position[best[0]], position[best[1]], position[best[2]], position[best[3]]});
    char text[160];
    std::snprintf(text, sizeof text, " (window %.2f, scale %.3g, worst corner %.1f deg, modulus estimate %.2f)",
                  kCornerWindow, scale, angle[worst], modulus);
    *detail = text;
  }
  return best;
}

}  // namespace

double default_corner_scale(const TriMesh& mesh) {
  double area = 0;
  for (const double a : face_areas(mesh)) area += a;
  return std::sqrt(area / 4000.0);
}

double boundary_corner_angle_deg(const TriMesh& mesh, int vertex, double arc) {
  const BoundaryCurve c = boundary_curve(mesh, false);
  if (vertex < 0 || vertex >= mesh.num_vertices() || c.index.empty() || c.index[vertex] < 0)
    throw InputError("invalid-corners", "vertex " + std::to_string(vertex) + " is not on the boundary");
  return corner_angle(mesh, c, c.index[vertex], arc);
}

ClearCorners find_clear_corners(const TriMesh& mesh) {
  const BoundaryCurve c = boundary_curve(mesh, true);
  if (c.loop.size() < 4) return {};
  ClearCorners search = corners_at_turns(c);
  if (search.corners)
    for (int& k : *search.corners) k = c.loop[k];
  return search;
}

std::array<int, 4> choose_rectangle_corners(const TriMesh& mesh, std::string* method, double corner_scale) {
  const EdgeTopology topology = build_edge_topology(mesh);
  const std::vector<int> loop = boundary_loop(mesh);
  const auto system = conformal_detail::make_cetm_system(mesh, topology, loop.empty() ? 0 : loop[0]);
  return conformal_detail::choose_corners(mesh, topology, *system,
                                          corner_scale > 0 ? corner_scale : default_corner_scale(mesh), method);
}

namespace conformal_detail {

struct CornerChoice::State {
  const TriMesh& mesh;
  const EdgeTopology& topology;
  LaplacianSystem& system;
  double corner_scale;
  BoundaryCurve curve;
  std::optional<std::array<int, 4>> at_turns;  // loop indices of rule 1's corners
  HarmonicMeasureProblem harmonic;             // rule 2's, when rule 1 found none
};

CornerChoice::CornerChoice(const TriMesh& mesh, const EdgeTopology& topology, LaplacianSystem& system,
                           double corner_scale)
    : state_(std::make_unique<State>(State{mesh, topology, system, corner_scale, boundary_curve(mesh, true), {}, {}})) {
  const BoundaryCurve& c = state_->curve;
  if (c.loop.size() < 4)
    throw InputError("invalid-corners", "the boundary has " + std::to_string(c.loop.size()) +
                                            " vertices; four distinct corners need at least 4");
  state_->at_turns = corners_at_turns(c).corners;
  if (!state_->at_turns) state_->harmonic = harmonic_measure_problem(mesh, topology, system, c);
}

CornerChoice::~CornerChoice() = default;

std::array<int, 4> CornerChoice::choose(std::string* method) {
  const State& s = *state_;
  const BoundaryCurve& c = s.curve;
  std::array<int, 4> at;
  if (s.at_turns) {
    at = *s.at_turns;
    if (method) *method = "boundary-turns";
  } else {
    std::string detail;
    const std::vector<double> position = harmonic_positions(s.harmonic, s.topology, s.system, c);
    at = corners_by_harmonic_measure(s.mesh, c, position, s.corner_scale, &detail);
    if (method) *method = "harmonic-measure+corner-angles" + detail;
  }
  return {c.loop[at[0]], c.loop[at[1]], c.loop[at[2]], c.loop[at[3]]};
}

std::array<int, 4> choose_corners(const TriMesh& mesh, const EdgeTopology& topology, LaplacianSystem& system,
                                  double corner_scale, std::string* method) {
  return CornerChoice(mesh, topology, system, corner_scale).choose(method);
}

std::array<double, 4> corner_angles_deg(const TriMesh& mesh, const std::array<int, 4>& corners, double arc) {
  const BoundaryCurve c = boundary_curve(mesh, false);
  std::array<double, 4> out{};
  for (int k = 0; k < 4; ++k) {
    const int v = corners[k];
    if (v < 0 || v >= mesh.num_vertices() || c.index.empty() || c.index[v] < 0)
      throw InputError("invalid-corners", "vertex " + std::to_string(v) + " is not on the boundary");
    out[k] = corner_angle(mesh, c, c.index[v], arc);
  }
  return out;
}

}  // namespace conformal_detail

}  // namespace otquad
