#include "core/conformal/layout.h"

#include <algorithm>
#include <cmath>
#include <queue>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include "core/conformal/triangle_metric.h"

namespace otquad::conformal_detail {

namespace {

// Edge-hop distance of every vertex from the boundary.
std::vector<int> depth_from_boundary(const TriMesh& mesh, const EdgeTopology& topology) {
  const int n = mesh.num_vertices();
  const VertexNeighbours adjacent = vertex_neighbours(topology, n);
  std::vector<int> depth(n, -1);
  std::vector<int> queue;
  for (size_t e = 0; e < topology.edge_faces.size(); ++e)
    if (topology.edge_faces[e][1] < 0)
      for (int v : topology.edge_vertices[e])
        if (depth[v] < 0) depth[v] = 0, queue.push_back(v);
  for (size_t head = 0; head < queue.size(); ++head) {
    const int v = queue[head];
    for (int i = adjacent.offsets[v]; i < adjacent.offsets[v + 1]; ++i) {
      const int w = adjacent.neighbours[i];
      if (depth[w] < 0) depth[w] = depth[v] + 1, queue.push_back(w);
    }
  }
  for (int& d : depth) d = std::max(d, 0);
  return depth;
}

}  // namespace

std::vector<Eigen::Vector2d> layout_from_lengths(const TriMesh& mesh, const EdgeTopology& topology,
                                                 const std::vector<double>& lengths) {
  const int n = mesh.num_vertices(), m = mesh.num_faces();
  std::vector<TriangleAngles> angles(m);
  std::vector<double> quality(m);
  std::vector<int> depth;
  // The serial breadth-first search beside the angles (a third of their time at 221k vertices).
  tbb::parallel_invoke(
      [&] {
        tbb::parallel_for(tbb::blocked_range<int>(0, m, 8192), [&](const tbb::blocked_range<int>& range) {
          for (int f = range.begin(); f < range.end(); ++f) {
            const auto& fe = topology.face_edges[f];
            angles[f] = triangle_angles({lengths[fe[0]], lengths[fe[1]], lengths[fe[2]]});
            quality[f] = angles[f].degenerate ? -1.0
                                              : std::min({angles[f].angle[0], angles[f].angle[1], angles[f].angle[2]});
          }
        });
      },
      [&] { depth = depth_from_boundary(mesh, topology); });
  int start = 0;
  long best = -1;
  for (int f = 0; f < m; ++f) {
    const auto& t = mesh.faces[f];
    // Deepest first, then best shaped, as one key.
    const long key = static_cast<long>(std::min({depth[t[0]], depth[t[1]], depth[t[2]]})) * 4 +
                     (quality[f] > 0.5 ? 3 : quality[f] > 0.2 ? 2 : quality[f] > 0 ? 1 : 0);
    if (key > best) best = key, start = f;
  }

  std::vector<Eigen::Vector2d> uv(n, Eigen::Vector2d::Zero());
  std::vector<char> placed(n, 0), done(m, 0), queued(m, 0);
  {
    const auto& t = mesh.faces[start];
    const auto& fe = topology.face_edges[start];
    const double l01 = lengths[fe[2]], l02 = lengths[fe[1]];
    const double a0 = angles[start].angle[0];
    uv[t[0]] = {0, 0};
    uv[t[1]] = {l01, 0};
    uv[t[2]] = {l02 * std::cos(a0), l02 * std::sin(a0)};
    placed[t[0]] = placed[t[1]] = placed[t[2]] = 1;
  }
  // Entries are unique per face, so queueing a face once pops the faces in the same order as
  // queueing it again from each neighbour would, at a third of the pushes.
  using Entry = std::pair<double, int>;  // (quality, face)
  std::priority_queue<Entry> queue;
  auto push_neighbours = [&](int f) {
    done[f] = 1;
    for (int e : topology.face_edges[f])
      for (int g : topology.edge_faces[e])
        if (g >= 0 && !done[g] && !queued[g]) queued[g] = 1, queue.push({quality[g], g});
  };
  push_neighbours(start);
  while (!queue.empty()) {
    const int f = queue.top().second;
    queue.pop();
    if (done[f]) continue;
    const auto& t = mesh.faces[f];
    int missing = -1, count = 0;
    for (int k = 0; k < 3; ++k)
      if (!placed[t[k]]) missing = k, ++count;
    if (count == 1) {
      // Corner k is placed from the directed edge (i -> j) = (t[k+1] -> t[k+2]): counter-clockwise
      // faces have k to the left of it, at angle `angle[i]` from the edge direction.
      const int k = missing, i = (k + 1) % 3, j = (k + 2) % 3;
      const Eigen::Vector2d pi = uv[t[i]], pj = uv[t[j]];
      const Eigen::Vector2d dir = (pj - pi).normalized();
      const double a = angles[f].angle[i];
      const double len_ik = lengths[topology.face_edges[f][j]];
      const Eigen::Vector2d rotated(std::cos(a) * dir.x() - std::sin(a) * dir.y(),
                                    std::sin(a) * dir.x() + std::cos(a) * dir.y());
      uv[t[k]] = pi + len_ik * rotated;
      placed[t[k]] = 1;
    }
    push_neighbours(f);
  }
  return uv;
}

RectangleFit fit_rectangle(std::vector<Eigen::Vector2d>& uv, const DiskSides& sides, double target_area) {
  RectangleFit fit;
  const Eigen::Vector2d origin = uv[sides.corners[0]];
  const Eigen::Vector2d axis = (uv[sides.corners[1]] - origin).normalized();
  for (auto& p : uv) {
    const Eigen::Vector2d q = p - origin;
    p = {axis.x() * q.x() + axis.y() * q.y(), -axis.y() * q.x() + axis.x() * q.y()};
  }
  auto mean = [&](int side, int coordinate) {
    double sum = 0;
    for (int v : sides.sides[side]) sum += uv[v][coordinate];
    return sum / sides.sides[side].size();
  };
  const double bottom = mean(0, 1), right = mean(1, 0), top = mean(2, 1), left = mean(3, 0);
  const double w = right - left, h = top - bottom;
  if (!(w > 0) || !(h > 0) || !std::isfinite(w * h)) {
    fit.failure = "the layout is not a rectangle (width " + std::to_string(w) + ", height " + std::to_string(h) + ")";
    return fit;
  }
  const double s = std::sqrt(target_area / (w * h));
  for (auto& p : uv) p = {(p.x() - left) * s, (p.y() - bottom) * s};
  fit.width = w * s;
  fit.height = h * s;
  for (int v : sides.sides[0]) uv[v].y() = 0;
  for (int v : sides.sides[1]) uv[v].x() = fit.width;
  for (int v : sides.sides[2]) uv[v].y() = fit.height;
  for (int v : sides.sides[3]) uv[v].x() = 0;

  // Along each side the free coordinate must run strictly from one corner to the next.
  for (int k = 0; k < 4; ++k) {
    const int coordinate = k % 2 == 0 ? 0 : 1;
    const double sign = k < 2 ? 1.0 : -1.0;
    const auto& side = sides.sides[k];
    for (size_t i = 1; i < side.size(); ++i) {
      if (!(sign * uv[side[i]][coordinate] > sign * uv[side[i - 1]][coordinate])) {
        fit.failure = "side " + std::to_string(k) + " out of order at vertex " + std::to_string(side[i]);
        return fit;
      }
    }
  }
  fit.ok = true;
  return fit;
}

}  // namespace otquad::conformal_detail
