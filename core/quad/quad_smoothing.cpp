// Quad-quality post-pass in the parameter domain.
//
// Why the parameter domain: every node must stay on the surface, and a parameter point has
// exactly one surface point (the PL image), so moving in uv and re-mapping keeps nodes on the
// surface for free and keeps border nodes on the boundary when they slide along the domain's
// boundary. Why local and bounded in area: OT made all template cells of equal parameter area,
// which is what makes surface area follow 1 / rho; a global smoother would undo that, so only the
// neighbourhoods of failing quads move and every touched quad keeps its parameter area within a
// bound of its template area.
//
// The energy of a node is that of its incident quads: a band penalty on corner angles outside
// the gates (measured against the surface normal, so an inverted quad reads 270-degree corners
// and is pushed back rather than being "convex" around its own flipped Newell normal), a weak
// squareness term so nodes one ring out help relax a sheared patch, and a parameter-area term.
// Steps are accepted only if they keep the guarantees listed at smooth_quads.
#include "core/quad/quad_smoothing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "core/common/errors.h"
#include "core/common/timer.h"

namespace otquad {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
// Energy weights: the band penalty is in (10 degrees)^2 per corner; the squareness term is much
// weaker so it never outweighs a gate; the area term is 0.1 at the hard bound. Measured on
// lion_8k (2000 quads, uniform and 9:1 bump): area weight 1 leaves about twice as many quads
// outside the angle gate as 0.1 (the area term then holds nodes in local minima), 0.03 is no
// better than 0.1; squareness 0.1 against 0.01 changes little.
constexpr double kBandScaleDeg = 10.0;
constexpr double kSquareWeight = 0.01;
constexpr double kAreaWeight = 0.1;
// Finite-difference step and first line-search step, relative to a node's cell size.
constexpr double kGradientStep = 1e-4;
constexpr double kFirstStep = 0.25;
constexpr double kMinStep = 1e-3;
constexpr double kRadiusShrink = 0.25;
// Fold repair: quads below this scaled Jacobian are repaired (a margin above 0, where rounding
// or the next node's move would fold them again), and a step must raise the lowest incident
// scaled Jacobian by at least kMinFoldGain.
constexpr double kFoldMargin = 0.05;
constexpr double kMinFoldGain = 1e-4;
constexpr int kFoldStepsPerNode = 5;
// Fold repair's neighbourhoods grow to this many quad rings whatever max_ring is: folds are few,
// so wide neighbourhoods are cheap there.
constexpr int kFoldMaxRing = 4;
constexpr int kFoldWideRing = 8;  // for the quads still folded after kFoldMaxRing
// The second set of wide rounds' bound on a touched quad's parameter area change (all other
// rounds keep max_area_change): a quad across a thin ridge often cannot unfold without growing or
// shrinking its neighbours' parameter cells by more than a quarter, and a folded element is worse
// for the user than one element whose area strays from 1 / rho. Bench_pipeline, 4000 quads, bound
// 0.25 -> 0.5: folded quads cowhead_15k O-grid uniform 8 -> 0, aphrodite_56k O-grid uniform 1 -> 0,
// lion_8k rectangle 9:1 bump 1 -> 0 (R^2 0.966 -> 0.964); aphrodite_sub_221k rectangle bump stays
// 1 (0.75 does no better there). The 0.25 rounds go first: on human_brain_48k rectangle with the
// bump they leave 0 folded quads where the 0.5 rounds alone leave 1.
constexpr double kWideFoldAreaChange = 0.5;
constexpr int kFoldRounds = 40;
// Gate-score gain per round below which a quad stops drawing its nodes into the rounds.
constexpr double kMinQuadProgress = 0.03;
// A round that lowers the total shortfall below target by less than this fraction has stalled
// (then the neighbourhood grows, or the rounds end). On aphrodite_sub_221k, 4000 quads, 1 % ran
// 13 rounds for a 20 % lower shortfall, 3 % (with kMinQuadProgress) 7 rounds for 16 %.
constexpr double kMinRoundProgress = 0.03;
// Gauss-Newton steps of the surface-to-parameter pull-back of a relaxed position.
constexpr int kPullbackSteps = 4;

// atan2 to about 1e-5 rad (6e-4 degrees; a minimax polynomial of atan on [0, 1]): the pass
// takes four angles per quad per trial, and libm's atan2 was a sixth of its time.
double fast_atan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double hi = std::max(ax, ay);
  if (!(hi > 0)) return 0.0;
  const double a = std::min(ax, ay) / hi, s = a * a;
  double r = ((((-0.0117212 * s + 0.05265332) * s - 0.11643287) * s + 0.19354346) * s - 0.33262348) * s + 0.99997723;
  r *= a;
  if (ay > ax) r = 0.5 * M_PI - r;
  if (x < 0) r = M_PI - r;
  return y < 0 ? -r : r;
}

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

double signed_area(const std::array<Eigen::Vector2d, 4>& u) {
  double a = 0;
  for (int k = 0; k < 4; ++k) a += cross2(u[k], u[(k + 1) % 4]);
  return 0.5 * a;
}

Eigen::Vector3d face_normal(const TriMesh& mesh, int f) {
  if (f < 0 || f >= mesh.num_faces()) return Eigen::Vector3d::Zero();
  const auto& t = mesh.faces[f];
  const Eigen::Vector3d n = (mesh.positions[t[1]] - mesh.positions[t[0]]).cross(mesh.positions[t[2]] - mesh.positions[t[0]]);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

void check_quads(const QuadMesh& quads, const char* who) {
  const int num_nodes = static_cast<int>(quads.nodes.size());
  if (quads.params.size() != quads.nodes.size())
    throw InputError("params-size", std::string(who) + ": " + std::to_string(quads.params.size()) +
                                        " parameters for " + std::to_string(num_nodes) + " nodes");
  for (size_t q = 0; q < quads.quads.size(); ++q)
    for (int id : quads.quads[q])
      if (id < 0 || id >= num_nodes)
        throw InputError("bad-quad-index", std::string(who) + ": quad " + std::to_string(q) +
                                               " refers to node " + std::to_string(id) + " of " +
                                               std::to_string(num_nodes));
}

// Nodes on an edge that only one quad has.
std::vector<bool> topological_boundary(const QuadMesh& quads) {
  std::vector<std::pair<int, int>> edges;
  edges.reserve(quads.quads.size() * 4);
  for (const auto& q : quads.quads)
    for (int k = 0; k < 4; ++k) edges.emplace_back(std::minmax(q[k], q[(k + 1) % 4]));
  std::sort(edges.begin(), edges.end());
  std::vector<bool> boundary(quads.nodes.size(), false);
  for (size_t e = 0; e < edges.size();) {
    size_t end = e;
    while (end < edges.size() && edges[end] == edges[e]) ++end;
    if (end - e == 1) boundary[edges[e].first] = boundary[edges[e].second] = true;
    e = end;
  }
  return boundary;
}

struct QuadEval {
  double energy = 0;
  double score = 0;          // min of the two below
  double newell_score = 0;   // gate score as reported (the quad's own Newell normal)
  double surface_score = 0;  // gate score with angles signed by the surface normal
  double sj = 0;             // scaled Jacobian as reported
  double fold_sj = 0;        // that, and for an inverted quad also against the surface normal
  double area_change = 0;
  bool param_ok = true;
};

class Smoother {
 public:
  Smoother(QuadMesh& quads, const ParamLocator& locator, const NodeConstraints& constraints,
           const QuadSmoothingOptions& options)
      : q_(quads), locator_(locator), constraints_(constraints), options_(options) {
    const size_t num_nodes = q_.nodes.size();
    node_quads_.resize(num_nodes);
    for (int f = 0; f < static_cast<int>(q_.quads.size()); ++f)
      for (int id : q_.quads[f]) node_quads_[id].push_back(f);
    area0_.resize(q_.quads.size());
    for (size_t f = 0; f < q_.quads.size(); ++f) area0_[f] = signed_area(params_of(static_cast<int>(f)));
    scale_.resize(num_nodes, 0.0);
    for (size_t n = 0; n < num_nodes; ++n) {
      double sum = 0;
      for (int f : node_quads_[n]) sum += std::abs(area0_[f]);
      scale_[n] = node_quads_[n].empty() ? 0.0 : std::sqrt(sum / node_quads_[n].size());
    }
    start_params_ = q_.params;
    radius_.resize(num_nodes);
    for (size_t n = 0; n < num_nodes; ++n) radius_[n] = kFirstStep * scale_[n];
    neighbours_.resize(num_nodes);
    for (const auto& quad : q_.quads)
      for (int k = 0; k < 4; ++k) {
        const int a = quad[k], b = quad[(k + 1) % 4];
        if (std::find(neighbours_[a].begin(), neighbours_[a].end(), b) == neighbours_[a].end()) {
          neighbours_[a].push_back(b);
          neighbours_[b].push_back(a);
        }
      }
    normal_.resize(num_nodes);
    moved_at_.assign(num_nodes, 0);
    stuck_since_.assign(num_nodes, -1);
    target_ = 1.0 + options_.score_margin;
  }

  // Locates every node once: its surface normal, and whether it is where its parameter maps.
  int check_on_surface() {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const auto& p : locator_.mesh().positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const double tolerance = 1e-9 * (hi - lo).norm();
    int off = 0;
    for (size_t n = 0; n < q_.nodes.size(); ++n) {
      const ParamLocation where = locator_.locate(q_.params[n]);
      normal_[n] = face_normal(locator_.mesh(), where.triangle);
      if (where.triangle >= 0 && (locator_.surface_point(where) - q_.nodes[n]).norm() > tolerance) ++off;
    }
    return off;
  }

  double score_of(int f) const { return eval_current(f).score; }

  std::vector<double> all_scores() const {
    std::vector<double> s(q_.quads.size());
    for (size_t f = 0; f < s.size(); ++f) s[f] = score_of(static_cast<int>(f));
    return s;
  }

  double badness(const std::vector<double>& scores) const {
    double sum = 0;
    for (double s : scores) sum += std::max(0.0, target_ - s);
    return sum;
  }

  double target() const { return target_; }

  // Movable nodes within `ring` quad rings of the quads scoring below `threshold`, worst
  // neighbourhood first.
  std::vector<int> active_nodes(const std::vector<double>& scores, int ring, double threshold) const {
    std::vector<int> depth(q_.nodes.size(), -1), frontier;
    for (size_t f = 0; f < scores.size(); ++f)
      if (scores[f] < threshold)
        for (int id : q_.quads[f])
          if (depth[id] < 0) {
            depth[id] = 0;
            frontier.push_back(id);
          }
    for (int d = 1; d < ring; ++d) {
      std::vector<int> next;
      for (int n : frontier)
        for (int f : node_quads_[n])
          for (int id : q_.quads[f])
            if (depth[id] < 0) {
              depth[id] = d;
              next.push_back(id);
            }
      frontier = std::move(next);
    }
    std::vector<std::pair<double, int>> keyed;
    for (size_t n = 0; n < depth.size(); ++n) {
      if (depth[n] < 0 || constraints_.role[n] == NodeRole::fixed) continue;
      double worst = std::numeric_limits<double>::infinity();
      for (int f : node_quads_[n]) worst = std::min(worst, scores[f]);
      keyed.emplace_back(worst, static_cast<int>(n));
    }
    std::sort(keyed.begin(), keyed.end());
    std::vector<int> order;
    for (const auto& [worst, n] : keyed) order.push_back(n);
    return order;
  }

  // Up to steps_per_node accepted descent steps; returns how many were taken.
  // A node whose last visit found no step is skipped until a node of its quads moves: its
  // candidates and their evaluation depend on nothing else, so the visit would fail again (most
  // visits of a stalled round are such repeats).
  int improve_node(int node) {
    if (stuck_since_[node] >= 0 && !neighbourhood_moved_since(node, stuck_since_[node])) return 0;
    int taken = 0;
    for (int s = 0; s < options_.steps_per_node; ++s) {
      if (!descend(node)) {
        stuck_since_[node] = move_count_;
        break;
      }
      ++taken;
      stuck_since_[node] = -1;
    }
    return taken;
  }

  bool neighbourhood_moved_since(int node, long when) const {
    for (int f : node_quads_[node])
      for (int id : q_.quads[f])
        if (moved_at_[id] > when) return true;
    return false;
  }

  double max_area_change() const {
    double worst = 0;
    for (size_t f = 0; f < q_.quads.size(); ++f)
      if (area0_[f] != 0)
        worst = std::max(worst, std::abs(signed_area(params_of(static_cast<int>(f))) / area0_[f] - 1.0));
    return worst;
  }

  void movement(long& moved, double& max_shift) const {
    moved = 0;
    max_shift = 0;
    for (size_t n = 0; n < q_.params.size(); ++n) {
      const double shift = (q_.params[n] - start_params_[n]).norm();
      moved += shift > 0;
      max_shift = std::max(max_shift, shift);
    }
  }

 private:
  std::array<Eigen::Vector2d, 4> params_of(int f) const {
    const auto& ids = q_.quads[f];
    return {q_.params[ids[0]], q_.params[ids[1]], q_.params[ids[2]], q_.params[ids[3]]};
  }

  // Quad f with node `moved` (if >= 0) at parameter p, surface point x, surface normal n.
  QuadEval eval_quad(int f, int moved, const Eigen::Vector2d& p, const Eigen::Vector3d& x,
                     const Eigen::Vector3d& n) const {
    const auto& ids = q_.quads[f];
    std::array<Eigen::Vector3d, 4> pts;
    std::array<Eigen::Vector2d, 4> uv;
    Eigen::Vector3d ref = Eigen::Vector3d::Zero();
    for (int k = 0; k < 4; ++k) {
      const bool is_moved = ids[k] == moved;
      pts[k] = is_moved ? x : q_.nodes[ids[k]];
      uv[k] = is_moved ? p : q_.params[ids[k]];
      ref += is_moved ? n : normal_[ids[k]];
    }
    QuadEval e;
    // Angles against the quad's own (Newell) normal, as the gates measure them, unless that
    // points against the surface: then the quad is inverted and the surface normal tells.
    Eigen::Vector3d newell = (pts[2] - pts[0]).cross(pts[3] - pts[1]);
    const bool inverted = ref.norm() > 0 && newell.dot(ref) <= 0;
    if (newell.norm() > 0) newell.normalize();
    const CornerMeasures own = corner_measures(pts, newell);
    e.sj = e.fold_sj = own.min_sj;
    e.newell_score = own.score();
    if (inverted) {
      const CornerMeasures surface = corner_measures(pts, ref.normalized());
      e.fold_sj = std::min(e.fold_sj, surface.min_sj);
      e.surface_score = surface.score();
      e.energy = surface.energy;
    } else {
      e.surface_score = e.newell_score;
      e.energy = own.energy;
    }
    e.score = std::min(e.newell_score, e.surface_score);

    const ParamShape shape = param_shape(f, uv);
    if (!shape.usable) {
      e.param_ok = false;
      return e;
    }
    e.area_change = std::abs(shape.ratio - 1.0);
    e.energy += kAreaWeight * (shape.ratio - 1.0) * (shape.ratio - 1.0) / (area_bound_ * area_bound_);
    e.param_ok = shape.ok;
    return e;
  }

  // The parameter quad f with corners `uv`: its area over the template's, and whether it is
  // convex with its template orientation and within the area bound. Not usable when the template
  // cell is degenerate: nothing may move it.
  struct ParamShape {
    bool usable = false, ok = false;
    double ratio = 0;
  };
  ParamShape param_shape(int f, const std::array<Eigen::Vector2d, 4>& uv) const {
    ParamShape s;
    const double a0 = area0_[f];
    if (a0 == 0) return s;
    s.usable = true;
    s.ratio = signed_area(uv) / a0;
    s.ok = std::abs(s.ratio - 1.0) <= area_bound_;
    for (int k = 0; k < 4 && s.ok; ++k) s.ok = cross2(uv[(k + 1) % 4] - uv[k], uv[(k + 3) % 4] - uv[k]) * a0 > 0;
    return s;
  }

  // Whether node `node` at parameter p keeps every incident parameter quad acceptable: a trial
  // that fails this is rejected whatever its surface quads, so the surface need not be located.
  bool params_admissible(int node, const Eigen::Vector2d& p) const {
    for (int f : node_quads_[node]) {
      std::array<Eigen::Vector2d, 4> uv = params_of(f);
      for (int k = 0; k < 4; ++k)
        if (q_.quads[f][k] == node) uv[k] = p;
      if (!param_shape(f, uv).ok) return false;
    }
    return true;
  }

  struct CornerMeasures {
    double min_sj = std::numeric_limits<double>::infinity(), min_angle = 360, max_angle = 0, energy = 0;
    double score() const {
      return std::min({min_sj / kGateScaledJacobian, min_angle / kGateMinAngleDeg,
                       (180.0 - max_angle) / (180.0 - kGateMaxAngleDeg)});
    }
  };

  // measure_quad_shape's scaled Jacobian and signed angles against `normal`, and the band and
  // squareness energy of the angles (one atan2 per corner: it dominates the pass's time).
  CornerMeasures corner_measures(const std::array<Eigen::Vector3d, 4>& pts, const Eigen::Vector3d& normal) const {
    const double lo = kGateMinAngleDeg * target_, hi = 180.0 - kGateMinAngleDeg * target_;
    CornerMeasures m;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d next = pts[(k + 1) % 4] - pts[k], prev = pts[(k + 3) % 4] - pts[k];
      const double ln = next.norm(), lp = prev.norm();
      const Eigen::Vector3d c = next.cross(prev);
      double angle = (ln > 0 && lp > 0) ? fast_atan2(c.dot(normal), next.dot(prev)) * kRadToDeg : 0.0;
      if (angle < 0) angle += 360;
      m.min_sj = std::min(m.min_sj, (ln > 0 && lp > 0) ? c.dot(normal) / (ln * lp) : 0.0);
      m.min_angle = std::min(m.min_angle, angle);
      m.max_angle = std::max(m.max_angle, angle);
      const double below = std::max(0.0, lo - angle), above = std::max(0.0, angle - hi);
      m.energy += (below * below + above * above) / (kBandScaleDeg * kBandScaleDeg);
      const double off_square = (angle - 90.0) / 90.0;
      m.energy += kSquareWeight * off_square * off_square;
    }
    return m;
  }

  QuadEval eval_current(int f) const {
    return eval_quad(f, -1, Eigen::Vector2d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  }

  struct NodeEval {
    double energy = 0, min_newell = 0, min_surface = 0, min_sj = 0, min_fold_sj = 0;
    bool ok = true;
    ParamLocation where;
    Eigen::Vector3d x = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
  };

  // Evaluation stops, not ok, as soon as the energy of the quads so far reaches `energy_cutoff`
  // (every term is non-negative, so the trial's energy can only be higher).
  NodeEval eval_node(int node, const Eigen::Vector2d& p,
                     double energy_cutoff = std::numeric_limits<double>::infinity()) const {
    NodeEval out;
    out.where = locator_.locate(p);
    if (out.where.triangle < 0) {
      out.ok = false;
      out.energy = std::numeric_limits<double>::infinity();
      return out;
    }
    // A free node outside the parameterisation would have no surface point of its own.
    out.ok = out.where.inside || constraints_.role[node] != NodeRole::free;
    out.x = locator_.surface_point(out.where);
    out.n = face_normal(locator_.mesh(), out.where.triangle);
    out.min_newell = out.min_surface = out.min_sj = out.min_fold_sj = std::numeric_limits<double>::infinity();
    for (int f : node_quads_[node]) {
      const QuadEval e = eval_quad(f, node, p, out.x, out.n);
      out.energy += e.energy;
      out.min_newell = std::min(out.min_newell, e.newell_score);
      out.min_surface = std::min(out.min_surface, e.surface_score);
      out.min_sj = std::min(out.min_sj, e.sj);
      out.min_fold_sj = std::min(out.min_fold_sj, e.fold_sj);
      out.ok = out.ok && e.param_ok;
      if (out.energy >= energy_cutoff) {
        out.ok = false;
        return out;
      }
    }
    return out;
  }

  Eigen::Vector2d constrain(int node, const Eigen::Vector2d& p) const {
    return constraints_.role[node] == NodeRole::boundary ? constraints_.project(node, p) : p;
  }

  // Where the node would sit if the surface quads around it were ideal: the mean of its
  // edge neighbours on the surface (boundary nodes: of their boundary neighbours), pulled back to
  // the parameter point of the nearby surface closest to it.
  std::optional<Eigen::Vector2d> relaxed_param(int node) const {
    Eigen::Vector3d target = Eigen::Vector3d::Zero();
    int count = 0;
    const bool on_boundary = constraints_.role[node] != NodeRole::free;
    for (int m : neighbours_[node]) {
      if (on_boundary && constraints_.role[m] == NodeRole::free) continue;
      target += q_.nodes[m];
      ++count;
    }
    if (count == 0) return std::nullopt;
    target /= count;
    return param_closest_to(target, node);
  }

  // A parameter point near the node whose surface point is close to target: Gauss-Newton on the
  // piecewise-linear map, each step the closest point of the current triangle's plane, mapped
  // back through that triangle's affine uv (O(1) per step, where a walk over the faces within
  // two cells cost ~1400 triangle tests per call on aphrodite_sub_221k and was 2/3 of the pass).
  // Displacements are capped at two cells; the caller's acceptance test judges the result.
  std::optional<Eigen::Vector2d> param_closest_to(const Eigen::Vector3d& target, int node) const {
    const TriMesh& mesh = locator_.mesh();
    const auto& uv = locator_.uv();
    const Eigen::Vector2d p0 = q_.params[node];
    const double radius = 2.0 * scale_[node];
    Eigen::Vector2d p = p0;
    int triangle = q_.node_triangle[node];
    for (int step = 0; step < kPullbackSteps; ++step) {
      if (triangle < 0 || triangle >= mesh.num_faces()) return std::nullopt;
      const auto& t = mesh.faces[triangle];
      const Eigen::Vector3d e1 = mesh.positions[t[1]] - mesh.positions[t[0]],
                            e2 = mesh.positions[t[2]] - mesh.positions[t[0]], d = target - mesh.positions[t[0]];
      Eigen::Matrix2d g;
      g << e1.dot(e1), e1.dot(e2), e1.dot(e2), e2.dot(e2);
      const double det = g.determinant();
      if (!(std::abs(det) > 1e-300)) break;
      const Eigen::Vector2d l = g.inverse() * Eigen::Vector2d(e1.dot(d), e2.dot(d));
      Eigen::Vector2d next = uv[t[0]] + l.x() * (uv[t[1]] - uv[t[0]]) + l.y() * (uv[t[2]] - uv[t[0]]);
      const Eigen::Vector2d shift = next - p0;
      if (shift.norm() > radius) next = p0 + shift * (radius / shift.norm());
      if (!next.allFinite()) break;
      const bool settled = (next - p).norm() <= 1e-9 * scale_[node];
      p = next;
      if (settled) break;
      triangle = locator_.locate(p).triangle;
    }
    return p;
  }

  // Neither measure of a node's worst incident quad may get worse (unless it stays above target),
  // nor may its energy rise.
  struct Acceptance {
    double energy = 0, newell = 0, surface = 0, sj = 0;
  };

  Acceptance acceptance(int node) const {
    Acceptance a;
    a.newell = a.surface = a.sj = std::numeric_limits<double>::infinity();
    for (int f : node_quads_[node]) {
      const QuadEval e = eval_current(f);
      a.energy += e.energy;
      a.newell = std::min(a.newell, e.newell_score);
      a.surface = std::min(a.surface, e.surface_score);
      a.sj = std::min(a.sj, e.sj);
    }
    a.newell = std::min(a.newell, target_);
    a.surface = std::min(a.surface, target_);
    a.sj = std::min(a.sj, kGateScaledJacobian * target_);
    return a;
  }

  // Among the trials (constrained, and other than where the node is) that `admissible` accepts,
  // the one `better` prefers to all others, if any. `cutoff(best so far or null)` is an energy
  // at or above which a trial can be neither admissible nor better, so its evaluation may stop.
  template <class Admissible, class Better, class Cutoff>
  std::optional<std::pair<NodeEval, Eigen::Vector2d>> best_trial(int node, const std::vector<Eigen::Vector2d>& trials,
                                                                 Admissible admissible, Better better,
                                                                 Cutoff cutoff) const {
    const Eigen::Vector2d p = q_.params[node];
    std::optional<std::pair<NodeEval, Eigen::Vector2d>> best;
    for (const Eigen::Vector2d& raw : trials) {
      const Eigen::Vector2d trial = constrain(node, raw);
      if (trial == p || !params_admissible(node, trial)) continue;
      NodeEval e = eval_node(node, trial, cutoff(best ? &best->first : nullptr));
      if (!e.ok || !admissible(e)) continue;
      if (!best || better(e, best->first)) best.emplace(std::move(e), trial);
    }
    return best;
  }

  // Steps towards the relaxed position (the fraction 1, 1/2, 1/4, 1/8 of the way), when it exists.
  void add_relaxed_trials(int node, std::vector<Eigen::Vector2d>& trials) const {
    const Eigen::Vector2d p = q_.params[node];
    if (const auto relaxed = relaxed_param(node))
      for (double t = 1.0; t > 0.1; t *= 0.5) trials.push_back(p + t * (*relaxed - p));
  }

  Eigen::Vector2d energy_gradient(int node) const {
    const Eigen::Vector2d p = q_.params[node];
    const double h = kGradientStep * scale_[node];
    Eigen::Vector2d gradient;
    for (int axis = 0; axis < 2; ++axis) {
      Eigen::Vector2d step = Eigen::Vector2d::Zero();
      step[axis] = h;
      const Eigen::Vector2d plus = constrain(node, p + step), minus = constrain(node, p - step);
      gradient[axis] = plus != minus ? (eval_node(node, plus).energy - eval_node(node, minus).energy) / (2 * h) : 0.0;
    }
    return gradient;
  }

  // One accepted move, the lowest-energy among: steps towards the relaxed position, then per step
  // radius (largest first) two steps along the energy's descent direction and a pattern of eight
  // (the map is piecewise linear on a fine triangulation, so the energy is rough at the cell scale
  // and a gradient alone stalls on kinks). Each node keeps the radius of its last accepted step
  // (doubled), so most visits try one radius instead of all; radii go down to kMinStep of a cell
  // because across a crease the map stretches a cell by 300:1 (h/untangle) and only such short
  // parameter steps move a surface corner by a fraction of a cell.
  bool descend(int node) {
    const Eigen::Vector2d p = q_.params[node];
    const double cell = scale_[node];
    if (!(cell > 0)) return false;
    const Acceptance floor = acceptance(node);
    auto admissible = [&](const NodeEval& e) {
      return e.energy < floor.energy && !(e.min_newell < floor.newell) && !(e.min_surface < floor.surface) &&
             !(e.min_sj < floor.sj);
    };
    auto lower_energy = [](const NodeEval& a, const NodeEval& b) { return a.energy < b.energy; };
    std::vector<Eigen::Vector2d> trials;
    add_relaxed_trials(node, trials);
    const Eigen::Vector2d gradient = energy_gradient(node);
    const bool has_gradient = gradient.allFinite() && gradient.norm() > 0;
    const Eigen::Vector2d down = has_gradient ? Eigen::Vector2d(-gradient.normalized()) : Eigen::Vector2d::Zero();
    for (double r = radius_[node]; r >= kMinStep * cell; r *= kRadiusShrink) {
      if (has_gradient) {
        trials.push_back(p + r * down);
        trials.push_back(p + 0.5 * r * down);
      }
      for (int k = 0; k < 8; ++k) trials.push_back(p + r * Eigen::Vector2d(std::cos(k * M_PI / 4), std::sin(k * M_PI / 4)));
      auto cutoff = [&](const NodeEval* best) { return best ? std::min(floor.energy, best->energy) : floor.energy; };
      if (const auto best = best_trial(node, trials, admissible, lower_energy, cutoff)) {
        place(node, best->second, best->first);
        radius_[node] = std::min(2 * r, kFirstStep * cell);
        return true;
      }
      trials.clear();
    }
    radius_[node] = kFirstStep * cell;
    return false;
  }

 public:
  // Fold repair: the incident quads' lowest scaled Jacobian (fold_sj) is raised, max-min, with
  // no regard to the energy, which trades a fold for many slightly better angles. Every radius is
  // tried at once (few nodes get here) and parameter quads keep their guarantees.
  bool untangle_step(int node) {
    const Eigen::Vector2d p = q_.params[node];
    const double cell = scale_[node];
    if (!(cell > 0)) return false;
    double current = std::numeric_limits<double>::infinity();
    for (int f : node_quads_[node]) current = std::min(current, eval_current(f).fold_sj);
    std::vector<Eigen::Vector2d> trials;
    add_relaxed_trials(node, trials);
    for (double r = kFirstStep * cell; r >= kMinStep * cell; r *= 0.5)
      for (int k = 0; k < 8; ++k)
        trials.push_back(p + r * Eigen::Vector2d(std::cos((k + 0.5 * (r < kFirstStep * cell)) * M_PI / 4),
                                                 std::sin((k + 0.5 * (r < kFirstStep * cell)) * M_PI / 4)));
    const auto best = best_trial(
        node, trials, [&](const NodeEval& e) { return e.min_fold_sj > current + kMinFoldGain; },
        [](const NodeEval& a, const NodeEval& b) { return a.min_fold_sj > b.min_fold_sj; },
        [](const NodeEval*) { return std::numeric_limits<double>::infinity(); });
    if (!best) return false;
    place(node, best->second, best->first);
    return true;
  }

  void place(int node, const Eigen::Vector2d& where, const NodeEval& e) {
    q_.params[node] = where;
    q_.nodes[node] = e.x;
    q_.node_triangle[node] = e.where.triangle;
    normal_[node] = e.n;
    moved_at_[node] = ++move_count_;
  }

  std::vector<double> all_fold_sj() const {
    std::vector<double> s(q_.quads.size());
    for (size_t f = 0; f < s.size(); ++f) s[f] = eval_current(static_cast<int>(f)).fold_sj;
    return s;
  }

  static double fold_deficit(const std::vector<double>& fold_sj) {
    double sum = 0;
    for (double sj : fold_sj) sum += std::max(0.0, kFoldMargin - sj);
    return sum;
  }

  const std::vector<int>& quads_of(int node) const { return node_quads_[node]; }
  void set_area_bound(double bound) { area_bound_ = bound; }

  // Where every node is, with the surface normal the smoother keeps for it, so a set of rounds can
  // be undone whole.
  struct Placement {
    std::vector<Eigen::Vector3d> nodes, normals;
    std::vector<Eigen::Vector2d> params;
    std::vector<int> node_triangle;
  };
  Placement placement() const { return {q_.nodes, normal_, q_.params, q_.node_triangle}; }
  void restore(const Placement& p) {
    q_.nodes = p.nodes;
    normal_ = p.normals;
    q_.params = p.params;
    q_.node_triangle = p.node_triangle;
  }

 private:
  QuadMesh& q_;
  const ParamLocator& locator_;
  const NodeConstraints& constraints_;
  const QuadSmoothingOptions& options_;
  double area_bound_ = options_.max_area_change;
  std::vector<std::vector<int>> node_quads_;
  std::vector<double> area0_, scale_;
  std::vector<double> radius_;  // per node: the first step radius of its next visit
  std::vector<Eigen::Vector2d> start_params_;
  std::vector<Eigen::Vector3d> normal_;
  std::vector<std::vector<int>> neighbours_;    // edge neighbours per node
  double target_ = 1.1;
  // Move clock: moved_at_[n] is the clock at node n's last move, stuck_since_[n] the clock at
  // its last visit without a step (-1: none since it last moved).
  long move_count_ = 0;
  std::vector<long> moved_at_, stuck_since_;
};

void check_inputs(const QuadMesh& quads, const NodeConstraints& constraints,
                  const QuadSmoothingOptions& options) {
  check_quads(quads, "smooth_quads");
  if (quads.node_triangle.size() != quads.nodes.size())
    throw InputError("params-size", "smooth_quads: " + std::to_string(quads.node_triangle.size()) +
                                        " node triangles for " + std::to_string(quads.nodes.size()) + " nodes");
  for (size_t n = 0; n < quads.params.size(); ++n)
    if (!quads.params[n].allFinite())
      throw InputError("params-not-finite", "smooth_quads: node " + std::to_string(n) + " has a non-finite parameter");
  if (constraints.role.size() != quads.nodes.size())
    throw InputError("constraints-size", "smooth_quads: " + std::to_string(constraints.role.size()) +
                                             " node roles for " + std::to_string(quads.nodes.size()) + " nodes");
  if (!constraints.project && std::find(constraints.role.begin(), constraints.role.end(), NodeRole::boundary) !=
                                  constraints.role.end())
    throw InputError("no-projection", "smooth_quads: boundary nodes need a boundary projection");
  if (!(options.max_area_change > 0 && options.max_area_change < 1) || !(options.score_margin >= 0) ||
      options.max_rounds < 0 || options.max_ring < 1 || options.steps_per_node < 1 ||
      !(options.time_limit_seconds > 0))
    throw InputError("bad-options", "smooth_quads: need 0 < max_area_change < 1, score_margin >= 0, "
                                    "max_rounds >= 0, max_ring >= 1, steps_per_node >= 1, time_limit_seconds > 0");
}

}  // namespace

double gate_score(const QuadShape& s) {
  return std::min({s.scaled_jacobian / kGateScaledJacobian, s.min_angle_deg / kGateMinAngleDeg,
                   (180.0 - s.max_angle_deg) / (180.0 - kGateMaxAngleDeg)});
}

QuadGateSummary summarize_gates(const QuadMesh& quads) {
  const QuadQuality q = measure_quad_quality(quads, 0);
  QuadGateSummary s;
  s.min_scaled_jacobian = q.scaled_jacobian.min;
  s.min_angle_deg = q.min_angle_deg.min;
  s.max_angle_deg = q.max_angle_deg.max;
  s.non_positive_jacobian = q.non_positive_jacobian;
  s.below_sj_0_3 = q.below_sj_0_3;
  s.angle_outside_30_150 = q.angle_outside_30_150;
  s.failing_any = q.failing_any_gate;
  return s;
}

NodeConstraints rectangle_constraints(const QuadMesh& quads, const Box2& domain) {
  check_quads(quads, "rectangle_constraints");
  const std::vector<bool> boundary = topological_boundary(quads);
  const double tolerance = 1e-9 * std::max(domain.width(), domain.height());
  // Per boundary node, which coordinate its side pins (0: x, 1: y) and to what value.
  std::vector<std::pair<int, double>> pin(quads.nodes.size(), {-1, 0.0});
  NodeConstraints c;
  c.role.assign(quads.nodes.size(), NodeRole::free);
  for (size_t n = 0; n < quads.nodes.size(); ++n) {
    if (!boundary[n]) continue;
    const Eigen::Vector2d& p = quads.params[n];
    const double dx = std::min(std::abs(p.x() - domain.lo.x()), std::abs(p.x() - domain.hi.x()));
    const double dy = std::min(std::abs(p.y() - domain.lo.y()), std::abs(p.y() - domain.hi.y()));
    if (dx <= tolerance && dy <= tolerance) {
      c.role[n] = NodeRole::fixed;
      continue;
    }
    c.role[n] = NodeRole::boundary;
    if (dx <= dy)
      pin[n] = {0, std::abs(p.x() - domain.lo.x()) <= std::abs(p.x() - domain.hi.x()) ? domain.lo.x() : domain.hi.x()};
    else
      pin[n] = {1, std::abs(p.y() - domain.lo.y()) <= std::abs(p.y() - domain.hi.y()) ? domain.lo.y() : domain.hi.y()};
  }
  c.project = [pin = std::move(pin), domain](int node, const Eigen::Vector2d& p) {
    Eigen::Vector2d out = p.cwiseMax(domain.lo).cwiseMin(domain.hi);
    const auto& [axis, value] = pin[node];
    if (axis >= 0) out[axis] = value;
    return out;
  };
  return c;
}

NodeConstraints disk_constraints(const QuadMesh& quads, const Eigen::Vector2d& centre, double radius,
                                 const std::vector<int>& fixed_nodes) {
  check_quads(quads, "disk_constraints");
  if (!(radius > 0) || !std::isfinite(radius) || !centre.allFinite())
    throw InputError("bad-domain", "disk_constraints: the disk needs a finite centre and a positive radius");
  const std::vector<bool> boundary = topological_boundary(quads);
  NodeConstraints c;
  c.role.assign(quads.nodes.size(), NodeRole::free);
  for (size_t n = 0; n < quads.nodes.size(); ++n)
    if (boundary[n]) c.role[n] = NodeRole::boundary;
  for (int n : fixed_nodes) {
    if (n < 0 || n >= static_cast<int>(quads.nodes.size()))
      throw InputError("bad-quad-index", "disk_constraints: fixed node " + std::to_string(n) + " does not exist");
    c.role[n] = NodeRole::fixed;
  }
  c.project = [centre, radius](int, const Eigen::Vector2d& p) {
    const Eigen::Vector2d d = p - centre;
    const double len = d.norm();
    return len > 0 ? Eigen::Vector2d(centre + d * (radius / len)) : Eigen::Vector2d(centre + Eigen::Vector2d(radius, 0));
  };
  return c;
}

// Rounds of fold repair on the nodes near quads whose fold scaled Jacobian is below `threshold`,
// from `ring` quad rings, growing the neighbourhood to `max_ring` while the folds' total deficit
// stalls.
void fold_rounds(Smoother& smoother, const QuadSmoothingOptions& options, const Timer& timer,
                 double threshold, int ring, int max_ring) {
  std::vector<double> fold_sj = smoother.all_fold_sj();
  double deficit = Smoother::fold_deficit(fold_sj);
  for (int round = 0; round < kFoldRounds && deficit > 0; ++round) {
    if (timer.seconds() > options.time_limit_seconds) break;
    for (int node : smoother.active_nodes(fold_sj, ring, threshold))
      for (int step = 0; step < kFoldStepsPerNode && smoother.untangle_step(node); ++step) {
      }
    fold_sj = smoother.all_fold_sj();
    const double now = Smoother::fold_deficit(fold_sj);
    if (now > deficit * 0.99) {
      if (ring >= max_ring) break;
      ++ring;
    }
    deficit = now;
  }
}

// After the rounds: the quads still folded or nearly so get their own rounds.
void repair_folds(Smoother& smoother, const QuadSmoothingOptions& options, const Timer& timer) {
  fold_rounds(smoother, options, timer, kFoldMargin, 1, kFoldMaxRing);
}

// The quads still folded after repair_folds (a quad across a thin ridge, whose corners' normals
// are 130-179 degrees apart) get rounds with wider neighbourhoods, kept only when they leave
// fewer folded quads: moves that unfold nothing only cost other quads their gates (aphrodite_56k
// O-grid, uniform: 750 -> 766 quads outside the gates for the same one fold). Rectangle, 9:1
// bump, 4000 quads (bench_pipeline): human_brain_48k 2 folded quads -> 0, aphrodite_56k 1 -> 1.
// When folds remain, a second set of wide rounds may change parameter areas by up to
// kWideFoldAreaChange, kept on the same condition.
void repair_remaining_folds(QuadMesh& quads, Smoother& smoother, const QuadSmoothingOptions& options,
                            const Timer& timer) {
  long folded = summarize_gates(quads).non_positive_jacobian;
  for (const double bound : {options.max_area_change, std::max(options.max_area_change, kWideFoldAreaChange)}) {
    if (folded == 0) return;
    const Smoother::Placement before = smoother.placement();
    smoother.set_area_bound(bound);
    fold_rounds(smoother, options, timer, std::numeric_limits<double>::min(), kFoldMaxRing + 1, kFoldWideRing);
    smoother.set_area_bound(options.max_area_change);
    const long now = summarize_gates(quads).non_positive_jacobian;
    if (now < folded) {
      folded = now;
      continue;
    }
    smoother.restore(before);
  }
}

QuadSmoothingReport smooth_quads(QuadMesh& quads, const ParamLocator& locator,
                                 const NodeConstraints& constraints, const QuadSmoothingOptions& options) {
  const Timer timer;
  check_inputs(quads, constraints, options);
  QuadSmoothingReport report;
  report.before = summarize_gates(quads);
  Smoother smoother(quads, locator, constraints, options);
  report.nodes_off_surface = smoother.check_on_surface();

  std::vector<double> scores = smoother.all_scores();
  double badness = smoother.badness(scores);
  int ring = 1;
  std::vector<double> previous;  // scores before the last round; empty: every quad below target is live
  for (int round = 0; round < options.max_rounds && badness > 0; ++round) {
    if (timer.seconds() > options.time_limit_seconds) break;
    ++report.rounds;
    // Quads that gained less than kMinQuadProgress in the last round sit in a shear the local
    // moves cannot undo; working around them again costs most of a round for nothing.
    std::vector<double> live = scores;
    for (size_t f = 0; f < previous.size(); ++f)
      if (scores[f] < previous[f] + kMinQuadProgress) live[f] = std::numeric_limits<double>::infinity();
    previous = scores;
    for (int node : smoother.active_nodes(live, ring, smoother.target()))
      report.node_moves += smoother.improve_node(node);
    scores = smoother.all_scores();
    const double now = smoother.badness(scores);
    // Little progress: widen the neighbourhood so the shear can spread over more cells.
    if (now > badness * (1.0 - kMinRoundProgress)) {
      if (ring >= options.max_ring) break;
      ++ring;
      previous.clear();
    }
    badness = now;
  }

  repair_folds(smoother, options, timer);
  repair_remaining_folds(quads, smoother, options, timer);
  report.after = summarize_gates(quads);
  smoother.movement(report.nodes_moved, report.max_param_shift);
  report.max_area_change = smoother.max_area_change();
  report.seconds = timer.seconds();
  return report;
}

}  // namespace otquad
