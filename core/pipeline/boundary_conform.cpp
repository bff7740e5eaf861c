#include "core/pipeline/boundary_conform.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/mesh/parameterization_check.h"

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

namespace {

// Incident faces of every vertex (CSR), built once per untangle call.
struct VertexFaces {
  std::vector<int> offsets, faces;
  VertexFaces(const TriMesh& mesh) : offsets(mesh.num_vertices() + 1, 0) {
    for (const auto& f : mesh.faces)
      for (int v : f) ++offsets[v + 1];
    for (int i = 0; i < mesh.num_vertices(); ++i) offsets[i + 1] += offsets[i];
    faces.resize(offsets.back());
    std::vector<int> fill(offsets.begin(), offsets.end() - 1);
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int v : mesh.faces[f]) faces[fill[v]++] = f;
  }
};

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

}  // namespace

// Untangling by moving each vertex of an inverted face into the kernel of its one-ring
// (Gauss-Seidel sweeps, growing the region while folds remain); where a ring is itself tangled
// the vertex falls back to the mean of its ring so the neighbours can sort out first.
UntangleResult untangle(const TriMesh& mesh, const std::vector<char>& is_boundary,
                        std::vector<Eigen::Vector2d>& uv, int max_rounds) {
  UntangleResult result;
  std::vector<int> bad = non_positive_faces(mesh.faces, uv);
  result.inverted_before = static_cast<int>(bad.size());
  if (bad.empty()) return result;

  const VertexFaces incident(mesh);
  const int n = mesh.num_vertices();
  std::vector<char> marked(n, 0);
  std::vector<int> active;
  while (!bad.empty() && result.rounds < max_rounds) {
    ++result.rounds;
    active.clear();
    for (int f : bad)
      for (int v : mesh.faces[f])
        if (!is_boundary[v] && !marked[v]) marked[v] = 1, active.push_back(v);
    const int grow = result.rounds / 5;  // stubborn folds get a wider region to move in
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
  result.inverted_after = static_cast<int>(bad.size());
  return result;
}

}  // namespace otquad
