#include "core/pipeline/boundary_conform.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include "core/common/errors.h"
#include "core/conformal/harmonic_fallback.h"

#include "core/mesh/parameterization_check.h"
#include "core/mesh/topology.h"

namespace otquad {
namespace {

// Makes t strictly increasing between fixed ends t.front() and t.back(), moving as little as the
// simple forward/backward pass allows (a centroid can overtake its neighbour near a corner).
void make_strictly_increasing(std::vector<double>& t) {
  if (t.size() < 3) return;
  const double span = t.back() - t.front();
  const double gap = span * 1e-9 / static_cast<double>(t.size());
  for (size_t i = 1; i + 1 < t.size(); ++i) t[i] = std::clamp(t[i], t.front() + gap * i, t.back() - gap * (t.size() - 1 - i));
  for (size_t i = 1; i + 1 < t.size(); ++i) t[i] = std::max(t[i], t[i - 1] + gap);
  for (size_t i = t.size() - 2; i >= 1; --i) t[i] = std::min(t[i], t[i + 1] - gap);
}

}  // namespace

void snap_to_domain_boundary(std::vector<Eigen::Vector2d>& uv, const Box2& domain,
                             const std::array<std::vector<int>, 4>& sides) {
  for (auto& p : uv) p = p.cwiseMax(domain.lo).cwiseMin(domain.hi);
  for (int k = 0; k < 4; ++k) {
    const auto& side = sides[k];
    // Side k goes from corner k to corner k+1; `axis` is the coordinate that varies along it.
    const int axis = (k % 2 == 0) ? 0 : 1;
    const double fixed = (k == 0) ? domain.lo.y() : (k == 1) ? domain.hi.x() : (k == 2) ? domain.hi.y() : domain.lo.x();
    const double sign = (k < 2) ? 1.0 : -1.0;  // sides 2 and 3 run towards decreasing coordinates
    std::vector<double> t(side.size());
    for (size_t i = 0; i < side.size(); ++i) t[i] = sign * uv[side[i]][axis];
    t.front() = sign * domain.corner(k)[axis];
    t.back() = sign * domain.corner(k + 1)[axis];
    make_strictly_increasing(t);
    for (size_t i = 0; i < side.size(); ++i) {
      uv[side[i]][axis] = sign * t[i];
      uv[side[i]][1 - axis] = fixed;
    }
  }
}

void snap_to_circle(std::vector<Eigen::Vector2d>& uv, const std::vector<int>& boundary,
                    const Eigen::Vector2d& center, double radius) {
  for (auto& p : uv) {
    const Eigen::Vector2d d = p - center;
    if (d.norm() > radius) p = center + d * (radius / d.norm());
  }
  if (boundary.size() < 3) return;
  // Angles unwrapped along the loop from the first vertex, then forced strictly increasing over
  // one turn: a centroid can overtake its neighbour, but the loop must stay in order on the circle.
  auto angle_of = [&](int v) { return std::atan2(uv[v].y() - center.y(), uv[v].x() - center.x()); };
  std::vector<double> t(boundary.size() + 1);
  t[0] = angle_of(boundary[0]);
  for (size_t i = 1; i < boundary.size(); ++i) {
    const double step = std::remainder(angle_of(boundary[i]) - angle_of(boundary[i - 1]), 2 * std::numbers::pi);
    t[i] = t[i - 1] + step;
  }
  t.back() = t[0] + 2 * std::numbers::pi;
  make_strictly_increasing(t);
  for (size_t i = 0; i < boundary.size(); ++i)
    uv[boundary[i]] = center + radius * Eigen::Vector2d(std::cos(t[i]), std::sin(t[i]));
}

void spread_crowded_on_circle(std::vector<Eigen::Vector2d>& uv, const std::vector<int>& boundary,
                              const Eigen::Vector2d& center, double radius, double min_gap_share) {
  const int nb = static_cast<int>(boundary.size());
  if (nb < 3) return;
  auto angle_of = [&](int v) { return std::atan2(uv[v].y() - center.y(), uv[v].x() - center.x()); };
  // gap[i]: the angle from boundary[i] to boundary[i + 1] (cyclic), all positive after snap_to_circle.
  std::vector<double> gap(nb);
  for (int i = 0; i < nb; ++i) {
    const double step = std::remainder(angle_of(boundary[(i + 1) % nb]) - angle_of(boundary[i]), 2 * std::numbers::pi);
    gap[i] = step > 0 ? step : 0;
  }
  const double min_gap = min_gap_share * 2 * std::numbers::pi / nb;
  std::vector<char> modified(nb, 0);
  for (int i = 0; i < nb; ++i) {
    if (gap[i] >= min_gap) continue;
    // The window of gaps around i grows until it holds min_gap each, then shares its angle evenly;
    // gaps outside it, and so every other vertex, stay.
    int lo = i, hi = i, count = 1;
    double sum = gap[i];
    while (sum < count * min_gap && count < nb) {
      hi = (hi + 1) % nb, sum += gap[hi], ++count;
      if (sum >= count * min_gap || count == nb) break;
      lo = (lo + nb - 1) % nb, sum += gap[lo], ++count;
    }
    for (int k = 0, j = lo; k < count; ++k, j = (j + 1) % nb) gap[j] = sum / count, modified[j] = 1;
  }
  if (std::find(modified.begin(), modified.end(), 1) == modified.end()) return;
  // Laid out again from a vertex beside no evened gap: each window keeps its total angle, so every
  // vertex outside the windows keeps its place.
  int ref = 0;
  for (int i = 0; i < nb; ++i)
    if (!modified[i] && !modified[(i + nb - 1) % nb]) {
      ref = i;
      break;
    }
  double t = angle_of(boundary[ref]);
  for (int k = 0; k < nb; ++k) {
    const int i = (ref + k) % nb;
    uv[boundary[i]] = center + radius * Eigen::Vector2d(std::cos(t), std::sin(t));
    t += gap[i];
  }
}

namespace {

using Polygon = std::vector<Eigen::Vector2d>;

// Keeps the part of `poly` strictly left of the directed line a -> b (Sutherland-Hodgman).
Polygon clip_left_of(const Polygon& poly, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  Polygon out;
  const Eigen::Vector2d d = b - a;
  auto side = [&](const Eigen::Vector2d& p) { return d.x() * (p.y() - a.y()) - d.y() * (p.x() - a.x()); };
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d &p = poly[i], &q = poly[(i + 1) % poly.size()];
    const double sp = side(p), sq = side(q);
    if (sp > 0) out.push_back(p);
    if ((sp > 0) != (sq > 0) && sp != sq) out.push_back(p + (sp / (sp - sq)) * (q - p));
  }
  return out;
}

Eigen::Vector2d polygon_centroid(const Polygon& poly, double* area) {
  double a = 0;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d &p = poly[i], &q = poly[(i + 1) % poly.size()];
    const double cross = p.x() * q.y() - q.x() * p.y();
    a += cross;
    c += cross * (p + q);
  }
  *area = 0.5 * a;
  return std::abs(a) > 0 ? Eigen::Vector2d(c / (3.0 * a)) : poly.front();
}

// The kernel of v's one-ring: where v can sit with every incident face counter-clockwise.
// Returns false when it is empty (the ring itself is tangled).
bool place_in_kernel(const TriMesh& mesh, const VertexFaces& incident, int v, std::vector<Eigen::Vector2d>& uv) {
  Eigen::Vector2d lo = uv[v], hi = uv[v];
  for (int e = incident.offsets[v]; e < incident.offsets[v + 1]; ++e)
    for (int w : mesh.faces[incident.faces[e]]) lo = lo.cwiseMin(uv[w]), hi = hi.cwiseMax(uv[w]);
  Polygon kernel{lo, {hi.x(), lo.y()}, hi, {lo.x(), hi.y()}};
  for (int e = incident.offsets[v]; e < incident.offsets[v + 1] && kernel.size() >= 3; ++e) {
    const auto& f = mesh.faces[incident.faces[e]];
    const int k = f[0] == v ? 0 : f[1] == v ? 1 : 2;
    kernel = clip_left_of(kernel, uv[f[(k + 1) % 3]], uv[f[(k + 2) % 3]]);
  }
  if (kernel.size() < 3) return false;
  double area = 0;
  const Eigen::Vector2d c = polygon_centroid(kernel, &area);
  if (!(area > 0)) return false;
  uv[v] = c;
  return true;
}

// Twice the signed area of v's incident faces' smallest, with v at `at`.
double smallest_incident_area(const TriMesh& mesh, const VertexFaces& incident, int v, const Eigen::Vector2d& at,
                              const std::vector<Eigen::Vector2d>& uv) {
  double smallest = std::numeric_limits<double>::infinity();
  for (int e = incident.offsets[v]; e < incident.offsets[v + 1]; ++e) {
    const auto& f = mesh.faces[incident.faces[e]];
    const int k = f[0] == v ? 0 : f[1] == v ? 1 : 2;
    const Eigen::Vector2d a = uv[f[(k + 1) % 3]] - at, b = uv[f[(k + 2) % 3]] - at;
    smallest = std::min(smallest, a.x() * b.y() - a.y() * b.x());
  }
  return smallest;
}

// Moves boundary vertex v along its boundary (between its two boundary neighbours: the vertices
// sharing exactly one incident face with it) to the sampled place whose incident faces are the
// least inverted, when that beats where it is.
void slide_boundary_vertex(const TriMesh& mesh, const VertexFaces& incident, int v, const BoundarySlide& slide,
                           std::vector<Eigen::Vector2d>& uv) {
  std::vector<std::pair<int, int>> seen;  // neighbour, faces shared with v
  for (int e = incident.offsets[v]; e < incident.offsets[v + 1]; ++e)
    for (int w : mesh.faces[incident.faces[e]]) {
      if (w == v) continue;
      auto it = std::find_if(seen.begin(), seen.end(), [&](const auto& s) { return s.first == w; });
      if (it == seen.end()) seen.push_back({w, 1});
      else ++it->second;
    }
  std::vector<int> ends;
  for (const auto& [w, count] : seen)
    if (count == 1) ends.push_back(w);
  if (ends.size() != 2) return;
  double best = smallest_incident_area(mesh, incident, v, uv[v], uv);
  std::optional<Eigen::Vector2d> best_at;
  constexpr int kSamples = 16;
  for (int k = 1; k < kSamples; ++k) {
    const double t = static_cast<double>(k) / kSamples;
    const std::optional<Eigen::Vector2d> at = slide(v, (1 - t) * uv[ends[0]] + t * uv[ends[1]]);
    if (!at) return;  // a vertex that must stay
    const double area = smallest_incident_area(mesh, incident, v, *at, uv);
    if (area > best) best = area, best_at = at;
  }
  if (best_at) uv[v] = *best_at;
}

}  // namespace

// Untangling by moving each vertex of an inverted face into the kernel of its one-ring
// (Gauss-Seidel sweeps, growing the region while folds remain); where a ring is itself tangled
// the vertex falls back to the mean of its ring so the neighbours can sort out first. Boundary
// vertices move only when that fails (measured: a split ear on a ragged crop of cowhead_15k left
// 1-3 faces inverted with its boundary vertices held), so untangled inputs keep their boundary.
UntangleResult untangle(const TriMesh& mesh, const std::vector<char>& is_boundary,
                        std::vector<Eigen::Vector2d>& uv, int max_rounds, const BoundarySlide& slide) {
  UntangleResult result;
  std::vector<int> bad = non_positive_faces(mesh.faces, uv);
  result.inverted_before = static_cast<int>(bad.size());
  if (bad.empty()) return result;

  const VertexFaces incident = vertex_faces(mesh);
  const int n = mesh.num_vertices();
  std::vector<char> marked(n, 0);
  std::vector<int> active;
  auto interior_rounds = [&](int rounds) {
    for (int round = 1; !bad.empty() && round <= rounds; ++round) {
      ++result.rounds;
      active.clear();
      for (int f : bad)
        for (int v : mesh.faces[f])
          if (!is_boundary[v] && !marked[v]) marked[v] = 1, active.push_back(v);
      const int grow = round / 5;  // stubborn folds get a wider region to move in
      for (int g = 0; g < grow; ++g) {
        const size_t count = active.size();
        for (size_t a = 0; a < count; ++a)
          for (int e = incident.offsets[active[a]]; e < incident.offsets[active[a] + 1]; ++e)
            for (int w : mesh.faces[incident.faces[e]])
              if (!is_boundary[w] && !marked[w]) marked[w] = 1, active.push_back(w);
      }
      for (int v : active) {
        if (!place_in_kernel(mesh, incident, v, uv)) {
          Eigen::Vector2d sum = Eigen::Vector2d::Zero();
          int count = 0;
          for (int e = incident.offsets[v]; e < incident.offsets[v + 1]; ++e)
            for (int w : mesh.faces[incident.faces[e]])
              if (w != v) sum += uv[w], ++count;
          uv[v] = sum / count;
        }
        marked[v] = 0;
      }
      bad = non_positive_faces(mesh.faces, uv);
    }
  };
  interior_rounds(max_rounds);
  constexpr int kSlideRounds = 10, kInteriorRoundsPerSlide = 10;
  for (int s = 0; slide && !bad.empty() && s < kSlideRounds; ++s) {
    for (int f : bad)
      for (int v : mesh.faces[f])
        if (is_boundary[v]) slide_boundary_vertex(mesh, incident, v, slide, uv);
    bad = non_positive_faces(mesh.faces, uv);
    interior_rounds(kInteriorRoundsPerSlide);
  }
  result.inverted_after = static_cast<int>(bad.size());
  return result;
}

namespace {

// Floater's weights over the interior vertices within 2, 4, 8... rings of start's inverted faces
// (all others held) until none is inverted; nullopt when that would move more than max_vertices
// or even the whole interior stays inverted.
std::optional<ReembedResult> reembed_in_rings(const TriMesh& mesh, const VertexFaces& incident,
                                              const std::vector<std::array<double, 3>>& lengths,
                                              const std::vector<char>& is_boundary, std::vector<Eigen::Vector2d>& start,
                                              int max_vertices) {
  const std::vector<int> bad = non_positive_faces(mesh.faces, start);
  if (bad.empty()) return ReembedResult{};
  const int n = mesh.num_vertices();
  // Ring distance from the inverted faces' vertices, breadth first over the faces.
  std::vector<int> ring(n, -1), frontier;
  for (int f : bad)
    for (int v : mesh.faces[f])
      if (ring[v] < 0) ring[v] = 0, frontier.push_back(v);
  int deepest = 0;
  for (size_t head = 0; head < frontier.size(); ++head) {
    const int v = frontier[head];
    for (int e = incident.offsets[v]; e < incident.offsets[v + 1]; ++e)
      for (int w : mesh.faces[incident.faces[e]])
        if (ring[w] < 0) ring[w] = ring[v] + 1, deepest = std::max(deepest, ring[w]), frontier.push_back(w);
  }
  std::vector<char> fixed(n);
  for (int rings = 2;; rings *= 2) {
    const bool whole = rings >= deepest;
    int moving = 0;
    for (int v = 0; v < n; ++v) {
      fixed[v] = is_boundary[v] || ring[v] < 0 || (!whole && ring[v] > rings);
      moving += !fixed[v];
    }
    if (moving > max_vertices) return std::nullopt;
    std::vector<Eigen::Vector2d> trial = start;
    conformal_detail::solve_mean_value_interior(mesh, lengths, fixed, trial, "re-embedding around inverted triangles");
    if (non_positive_faces(mesh.faces, trial).empty()) {
      start = std::move(trial);
      return ReembedResult{moving, whole ? deepest : rings, 0};
    }
    if (whole) return std::nullopt;
  }
}

}  // namespace

ReembedResult reembed_around_inverted(const TriMesh& mesh, const std::vector<char>& is_boundary,
                                      std::vector<Eigen::Vector2d>& uv,
                                      const std::function<void(std::vector<Eigen::Vector2d>&)>& spread_boundary,
                                      int max_vertices) {
  ReembedResult result;
  result.inverted_after = static_cast<int>(non_positive_faces(mesh.faces, uv).size());
  if (result.inverted_after == 0) return result;
  const VertexFaces incident = vertex_faces(mesh);
  const std::vector<std::array<double, 3>> lengths = conformal_detail::surface_face_lengths(mesh);
  // The boundary as it is first; spread where it crowds only if that fails, since spreading
  // moves every crowded stretch and so can invert faces far from the tangles (face_modelled_26k's
  // ragged crop, O-grid: 3 inverted faces before the spread, 22 after).
  std::vector<Eigen::Vector2d> trial = uv;
  std::optional<ReembedResult> done = reembed_in_rings(mesh, incident, lengths, is_boundary, trial, max_vertices);
  if (!done && spread_boundary) {
    trial = uv;
    spread_boundary(trial);
    done = reembed_in_rings(mesh, incident, lengths, is_boundary, trial, max_vertices);
  }
  if (!done) return result;  // uv as it was
  uv = std::move(trial);
  return *done;
}

namespace {

// Per triangle: the inverse edge matrix of its target shape (the surface triangle laid flat,
// scaled to the uv area rho asks for) and that shape's area.
struct TargetShapes {
  std::vector<Eigen::Matrix2d> inverse;
  std::vector<double> area;
};

TargetShapes target_shapes(const TriMesh& mesh, const std::vector<double>& rho,
                           const std::vector<Eigen::Vector2d>& uv) {
  const int nf = mesh.num_faces();
  TargetShapes out;
  out.inverse.resize(nf);
  out.area.resize(nf);
  std::vector<double> weight(nf);
  double uv_area = 0, weighted = 0;
  for (int t = 0; t < nf; ++t) {
    const auto& f = mesh.faces[t];
    const Eigen::Vector2d a = uv[f[1]] - uv[f[0]], b = uv[f[2]] - uv[f[0]];
    uv_area += 0.5 * (a.x() * b.y() - a.y() * b.x());
    const Eigen::Vector3d e1 = mesh.positions[f[1]] - mesh.positions[f[0]], e2 = mesh.positions[f[2]] - mesh.positions[f[0]];
    weight[t] = (rho[f[0]] + rho[f[1]] + rho[f[2]]) / 3.0 * 0.5 * e1.cross(e2).norm();
    weighted += weight[t];
  }
  const double scale = weighted > 0 ? uv_area / weighted : 0.0;  // uv area per unit of rho x surface area
  for (int t = 0; t < nf; ++t) {
    const auto& f = mesh.faces[t];
    const Eigen::Vector3d e1 = mesh.positions[f[1]] - mesh.positions[f[0]], e2 = mesh.positions[f[2]] - mesh.positions[f[0]];
    const double l1 = e1.norm(), twice_area = e1.cross(e2).norm();
    const double area = 0.5 * twice_area;
    Eigen::Matrix2d r;
    if (l1 > 0 && area > 0) r << l1, e2.dot(e1) / l1, 0, twice_area / l1;
    else r.setZero();
    const double s = area > 0 && scale > 0 ? std::sqrt(scale * weight[t] / area) : 0.0;
    r *= s;
    const double det = r.determinant();
    out.area[t] = 0.5 * det;
    out.inverse[t] = det > 0 ? Eigen::Matrix2d(r.inverse()) : Eigen::Matrix2d::Zero();
  }
  return out;
}

Eigen::Matrix2d uv_edges(const std::array<int, 3>& f, const std::vector<Eigen::Vector2d>& uv) {
  Eigen::Matrix2d d;
  d.col(0) = uv[f[1]] - uv[f[0]];
  d.col(1) = uv[f[2]] - uv[f[0]];
  return d;
}

// Symmetric Dirichlet energy of triangle t, area x (|J|^2 + |J^-1|^2) with J from the target
// shape to uv; infinite unless J keeps orientation. A degenerate target counts as 0 (nothing to
// match).
double triangle_energy(const TargetShapes& shapes, int t, const Eigen::Matrix2d& d) {
  if (!(shapes.area[t] > 0)) return 0.0;
  const Eigen::Matrix2d j = d * shapes.inverse[t];
  const double det = j.determinant();
  if (!(det > 0)) return std::numeric_limits<double>::infinity();
  const double f = j.squaredNorm();
  return shapes.area[t] * f * (1.0 + 1.0 / (det * det));
}

// The distortion the repair judges by: energy / (4 x target area), 1 for an exact match.
double triangle_distortion(const TargetShapes& shapes, int t, const Eigen::Matrix2d& d) {
  if (!(shapes.area[t] > 0)) return 1.0;
  return triangle_energy(shapes, t, d) / (4.0 * shapes.area[t]);
}

// A vertex step worth another visit lowers its ring energy by at least this fraction.
constexpr double kMinRelativeGain = 1e-2;

class StretchSolver {
 public:
  StretchSolver(const TriMesh& mesh, const VertexFaces& incident, const TargetShapes& shapes,
                std::vector<Eigen::Vector2d>& uv)
      : mesh_(mesh), incident_(incident), shapes_(shapes), uv_(uv) {}

  double ring_energy(int v) const {
    double e = 0;
    for (int k = incident_.offsets[v]; k < incident_.offsets[v + 1]; ++k) {
      const int t = incident_.faces[k];
      e += triangle_energy(shapes_, t, uv_edges(mesh_.faces[t], uv_));
    }
    return e;
  }

  // A few Newton steps (Hessian eigenvalues clamped positive) on v's ring energy. Returns the
  // energy decrease (0: no step found).
  double relax(int v) {
    double gain = 0;
    for (int k = 0; k < kStepsPerVisit; ++k) {
      const double g = step(v);
      gain += g;
      if (!(g > 0)) break;
    }
    return gain;
  }

 private:
  // Near a barrier Newton's step is short (it shrinks the gap to a degenerate triangle by about
  // a third), so the line search starts at the farthest point along the step that keeps the
  // ring positive (dets are linear in uv[v], so that point is exact), goes down by halves, and
  // keeps the lowest energy seen until it rises again.
  double step(int v) {
    const double e0 = ring_energy(v);
    if (!std::isfinite(e0)) return 0.0;
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    Eigen::Matrix2d h = Eigen::Matrix2d::Zero();
    double reach = kMaxStepScale;
    for (int k = incident_.offsets[v]; k < incident_.offsets[v + 1]; ++k) accumulate(incident_.faces[k], v, g, h);
    if (!g.allFinite() || !h.allFinite() || g.squaredNorm() == 0) return 0.0;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(h);
    Eigen::Vector2d lambda = eig.eigenvalues();
    const double floor = std::max(1e-300, 1e-6 * lambda.cwiseAbs().maxCoeff());
    lambda = lambda.cwiseMax(floor);
    const Eigen::Vector2d dir =
        -(eig.eigenvectors() * lambda.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose() * g);
    if (!dir.allFinite()) return 0.0;
    for (int k = incident_.offsets[v]; k < incident_.offsets[v + 1]; ++k) {
      const auto [det, slope] = det_along(incident_.faces[k], v, dir);
      if (slope < 0) reach = std::min(reach, -0.9 * det / slope);
    }
    const Eigen::Vector2d start = uv_[v];
    double best = e0, best_alpha = 0;
    for (double alpha = reach; alpha > kMinStepScale; alpha *= 0.5) {
      uv_[v] = start + alpha * dir;
      const double e = ring_energy(v);
      if (e < best) best = e, best_alpha = alpha;
      else if (best_alpha > 0) break;
    }
    uv_[v] = start + best_alpha * dir;
    return e0 - best;
  }

  // Triangle t's Jacobian J against its target and how it depends on the position of its vertex
  // v: d(edges)/d(uv[v]) = e_v c^T, so J = J0 + uv[v] w^T with w = R^-T c.
  struct MovedJacobian {
    Eigen::Vector2d w;
    Eigen::Matrix2d j;
    Eigen::Vector2d grad_det;  // of det J in uv[v]
  };
  MovedJacobian moved_jacobian(int t, int v) const {
    const auto& f = mesh_.faces[t];
    const int k = f[0] == v ? 0 : f[1] == v ? 1 : 2;
    const Eigen::Vector2d c = k == 0 ? Eigen::Vector2d(-1, -1) : k == 1 ? Eigen::Vector2d(1, 0) : Eigen::Vector2d(0, 1);
    MovedJacobian m;
    m.w = shapes_.inverse[t].transpose() * c;
    m.j = uv_edges(f, uv_) * shapes_.inverse[t];
    m.grad_det = Eigen::Vector2d(m.w.x() * m.j(1, 1) - m.w.y() * m.j(1, 0), m.w.y() * m.j(0, 0) - m.w.x() * m.j(0, 1));
    return m;
  }

  // det J of triangle t and its derivative along `dir` moved by vertex v.
  std::pair<double, double> det_along(int t, int v, const Eigen::Vector2d& dir) const {
    if (!(shapes_.area[t] > 0)) return {1.0, 0.0};
    const MovedJacobian m = moved_jacobian(t, v);
    return {m.j.determinant(), m.grad_det.dot(dir)};
  }

  static constexpr int kStepsPerVisit = 2;
  static constexpr double kMaxStepScale = 16, kMinStepScale = 1e-6;

  // Gradient and Hessian of triangle t's energy in the position of its vertex v.
  void accumulate(int t, int v, Eigen::Vector2d& g, Eigen::Matrix2d& h) const {
    if (!(shapes_.area[t] > 0)) return;
    const auto [w, j, grad_det] = moved_jacobian(t, v);
    const double det = j.determinant(), fro = j.squaredNorm(), a = shapes_.area[t];
    const Eigen::Vector2d grad_f = 2.0 * j * w;
    const double inv2 = 1.0 / (det * det), inv3 = inv2 / det, inv4 = inv2 * inv2;
    g += a * (grad_f * (1.0 + inv2) - 2.0 * fro * inv3 * grad_det);
    h += a * (2.0 * w.squaredNorm() * (1.0 + inv2) * Eigen::Matrix2d::Identity() -
              2.0 * inv3 * (grad_f * grad_det.transpose() + grad_det * grad_f.transpose()) +
              6.0 * fro * inv4 * grad_det * grad_det.transpose());
  }

  const TriMesh& mesh_;
  const VertexFaces& incident_;
  const TargetShapes& shapes_;
  std::vector<Eigen::Vector2d>& uv_;
};

// Interior vertices of the `bad` faces and `rings` rings of faces around them, ascending.
std::vector<int> repair_region(const TriMesh& mesh, const VertexFaces& incident, const std::vector<char>& is_boundary,
                               const std::vector<int>& bad, int rings) {
  std::vector<char> in(mesh.num_vertices(), 0);
  std::vector<int> region, frontier;
  for (int t : bad)
    for (int v : mesh.faces[t])
      if (!in[v]) in[v] = 1, frontier.push_back(v);
  for (int r = 0; r < rings; ++r) {
    std::vector<int> next;
    for (int v : frontier)
      for (int k = incident.offsets[v]; k < incident.offsets[v + 1]; ++k)
        for (int w : mesh.faces[incident.faces[k]])
          if (!in[w]) in[w] = 1, next.push_back(w);
    frontier = std::move(next);
  }
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (in[v] && !is_boundary[v]) region.push_back(v);
  return region;
}

}  // namespace

StretchRepairResult repair_stretch(const TriMesh& mesh, const std::vector<char>& is_boundary,
                                   const std::vector<double>& rho, std::vector<Eigen::Vector2d>& uv,
                                   const StretchRepairOptions& options) {
  const size_t n = static_cast<size_t>(mesh.num_vertices());
  if (uv.size() != n || rho.size() != n || is_boundary.size() != n)
    throw InputError("repair-size", "repair_stretch: need one uv, rho and boundary flag per vertex (" +
                                        std::to_string(n) + " vertices; got " + std::to_string(uv.size()) + ", " +
                                        std::to_string(rho.size()) + ", " + std::to_string(is_boundary.size()) + ")");
  if (!(options.max_distortion > 1) || options.rings < 0 || options.sweeps < 0)
    throw InputError("bad-options", "repair_stretch: need max_distortion > 1, rings >= 0, sweeps >= 0");
  StretchRepairResult result;
  const TargetShapes shapes = target_shapes(mesh, rho, uv);
  auto distorted = [&](double* worst) {
    std::vector<int> bad;
    *worst = 0;
    for (int t = 0; t < mesh.num_faces(); ++t) {
      const double d = triangle_distortion(shapes, t, uv_edges(mesh.faces[t], uv));
      *worst = std::max(*worst, d);
      if (!(d <= options.max_distortion)) bad.push_back(t);
    }
    return bad;
  };

  const std::vector<int> bad = distorted(&result.worst_before);
  result.distorted_before = result.distorted_after = static_cast<int>(bad.size());
  result.worst_after = result.worst_before;
  if (bad.empty()) return result;

  const VertexFaces incident = vertex_faces(mesh);
  const std::vector<int> region = repair_region(mesh, incident, is_boundary, bad, options.rings);
  const std::vector<Eigen::Vector2d> original = uv;
  StretchSolver solver(mesh, incident, shapes, uv);
  // Active set: a vertex is visited again only while it, or a vertex of its ring, still gains
  // more than kMinRelativeGain of its ring energy; most of a region sits in a shear of the OT map
  // that no local move improves, and revisiting it would be most of the cost.
  std::vector<char> in_region(n, 0), active(n, 0), next(n, 0);
  for (int v : region) in_region[v] = active[v] = 1;
  for (int sweep = 0; sweep < options.sweeps; ++sweep) {
    int improved = 0;
    std::fill(next.begin(), next.end(), 0);
    for (int v : region) {
      if (!active[v]) continue;
      const double before = solver.ring_energy(v);
      if (!(solver.relax(v) > kMinRelativeGain * before)) continue;
      ++improved;
      for (int k = incident.offsets[v]; k < incident.offsets[v + 1]; ++k)
        for (int w : mesh.faces[incident.faces[k]])
          if (in_region[w]) next[w] = 1;
    }
    if (improved == 0) break;
    std::swap(active, next);
  }
  if (!non_positive_faces(mesh.faces, uv).empty()) {
    uv = original;
    return result;
  }
  for (int v : region) result.vertices_moved += uv[v] != original[v];
  result.distorted_after = static_cast<int>(distorted(&result.worst_after).size());
  return result;
}

}  // namespace otquad
