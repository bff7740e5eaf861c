#include "core/pipeline/boundary_conform.h"

#include <algorithm>
#include <cmath>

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

UntangleResult untangle(const TriMesh& mesh, const std::vector<char>& is_boundary,
                        std::vector<Eigen::Vector2d>& uv, int max_rounds) {
  UntangleResult result;
  std::vector<int> bad = non_positive_faces(mesh.faces, uv);
  result.inverted_before = static_cast<int>(bad.size());
  if (bad.empty()) return result;

  // One-ring neighbours as a flat adjacency (built once; only touched vertices are moved).
  const int n = mesh.num_vertices();
  std::vector<int> offsets(n + 1, 0), ring;
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) offsets[f[k] + 1] += 2;
  for (int i = 0; i < n; ++i) offsets[i + 1] += offsets[i];
  ring.resize(offsets[n]);
  std::vector<int> fill(offsets.begin(), offsets.end() - 1);
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) {
      ring[fill[f[k]]++] = f[(k + 1) % 3];
      ring[fill[f[k]]++] = f[(k + 2) % 3];
    }

  std::vector<char> marked(n, 0);
  std::vector<int> active;
  while (!bad.empty() && result.rounds < max_rounds) {
    ++result.rounds;
    // Grow the moved region with the rounds so stubborn folds get more room.
    active.clear();
    for (int f : bad)
      for (int v : mesh.faces[f])
        if (!is_boundary[v] && !marked[v]) marked[v] = 1, active.push_back(v);
    const int grow = result.rounds / 10;
    for (int g = 0; g < grow; ++g) {
      const size_t count = active.size();
      for (size_t a = 0; a < count; ++a)
        for (int e = offsets[active[a]]; e < offsets[active[a] + 1]; ++e)
          if (int w = ring[e]; !is_boundary[w] && !marked[w]) marked[w] = 1, active.push_back(w);
    }
    for (int v : active) {
      Eigen::Vector2d sum = Eigen::Vector2d::Zero();
      for (int e = offsets[v]; e < offsets[v + 1]; ++e) sum += uv[ring[e]];
      uv[v] = sum / (offsets[v + 1] - offsets[v]);
      marked[v] = 0;
    }
    bad = non_positive_faces(mesh.faces, uv);
  }
  result.inverted_after = static_cast<int>(bad.size());
  return result;
}

}  // namespace otquad
