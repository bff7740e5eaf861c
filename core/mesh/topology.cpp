#include "core/mesh/topology.h"

#include <algorithm>
#include <cstddef>

#include <Eigen/Geometry>

namespace otquad {

namespace {

// Compressed per-vertex lists (counting sort): O(V + F), no hashing and no global sort.
struct VertexBuckets {
  std::vector<int> offsets;  // #V+1
  std::vector<int> items;
};

}  // namespace

EdgeTopology build_edge_topology(const TriMesh& mesh) {
  const int nv = mesh.num_vertices();
  const int nf = mesh.num_faces();
  EdgeTopology topo;
  topo.face_edges.assign(nf, {-1, -1, -1});

  // Bucket every corner (face*3 + k) by the smaller vertex of the edge opposite it; edges of one
  // bucket share their smaller vertex, so grouping by the larger one inside a (small) bucket
  // finds all uses of an edge.
  VertexBuckets buckets;
  buckets.offsets.assign(nv + 1, 0);
  auto opposite = [&](int f, int k) {
    const auto& t = mesh.faces[f];
    const int a = t[(k + 1) % 3], b = t[(k + 2) % 3];
    return std::array<int, 2>{std::min(a, b), std::max(a, b)};
  };
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) ++buckets.offsets[opposite(f, k)[0] + 1];
  for (int v = 0; v < nv; ++v) buckets.offsets[v + 1] += buckets.offsets[v];
  buckets.items.resize(static_cast<std::size_t>(nf) * 3);
  {
    std::vector<int> cursor(buckets.offsets.begin(), buckets.offsets.end() - 1);
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) buckets.items[cursor[opposite(f, k)[0]]++] = f * 3 + k;
  }

  topo.edge_vertices.reserve(static_cast<std::size_t>(nf) * 3 / 2 + 3);
  topo.edge_faces.reserve(topo.edge_vertices.capacity());
  for (int v = 0; v < nv; ++v) {
    auto first = buckets.items.begin() + buckets.offsets[v];
    auto last = buckets.items.begin() + buckets.offsets[v + 1];
    std::sort(first, last, [&](int c0, int c1) {
      const int b0 = opposite(c0 / 3, c0 % 3)[1], b1 = opposite(c1 / 3, c1 % 3)[1];
      return b0 != b1 ? b0 < b1 : c0 < c1;
    });
    for (auto it = first; it != last;) {
      const int b = opposite(*it / 3, *it % 3)[1];
      const int e = static_cast<int>(topo.edge_vertices.size());
      topo.edge_vertices.push_back({v, b});
      topo.edge_faces.push_back({-1, -1});
      int uses = 0;
      for (; it != last && opposite(*it / 3, *it % 3)[1] == b; ++it, ++uses) {
        topo.face_edges[*it / 3][*it % 3] = e;
        // A non-manifold edge (3+ faces) breaks the precondition; its extra faces are not listed.
        if (uses < 2) topo.edge_faces[e][uses] = *it / 3;
      }
    }
  }
  return topo;
}

VertexNeighbours vertex_neighbours(const EdgeTopology& topology, int num_vertices) {
  VertexNeighbours out;
  out.offsets.assign(num_vertices + 1, 0);
  out.neighbours.resize(2 * topology.edge_vertices.size());
  for (const auto& [a, b] : topology.edge_vertices) ++out.offsets[a + 1], ++out.offsets[b + 1];
  for (int v = 0; v < num_vertices; ++v) out.offsets[v + 1] += out.offsets[v];
  std::vector<int> fill(out.offsets.begin(), out.offsets.end() - 1);
  for (const auto& [a, b] : topology.edge_vertices) out.neighbours[fill[a]++] = b, out.neighbours[fill[b]++] = a;
  return out;
}

VertexFaces vertex_faces(const TriMesh& mesh) {
  VertexFaces out;
  out.offsets.assign(mesh.num_vertices() + 1, 0);
  for (const auto& f : mesh.faces)
    for (int v : f) ++out.offsets[v + 1];
  for (int i = 0; i < mesh.num_vertices(); ++i) out.offsets[i + 1] += out.offsets[i];
  out.faces.resize(out.offsets.back());
  std::vector<int> fill(out.offsets.begin(), out.offsets.end() - 1);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int v : mesh.faces[f]) out.faces[fill[v]++] = f;
  return out;
}

std::vector<int> loop_edges(const EdgeTopology& topology, const std::vector<int>& loop, int num_vertices) {
  std::vector<int> position(num_vertices, -1);
  for (size_t i = 0; i < loop.size(); ++i) position[loop[i]] = static_cast<int>(i);
  const int nb = static_cast<int>(loop.size());
  std::vector<int> out(nb, -1);
  for (size_t e = 0; e < topology.edge_vertices.size(); ++e) {
    if (topology.edge_faces[e][1] >= 0) continue;
    const auto [a, b] = topology.edge_vertices[e];
    const int pa = position[a], pb = position[b];
    if (pa < 0 || pb < 0) continue;
    if ((pa + 1) % nb == pb) out[pa] = static_cast<int>(e);
    else if ((pb + 1) % nb == pa) out[pb] = static_cast<int>(e);
  }
  return out;
}

std::vector<int> boundary_loop(const TriMesh& mesh) {
  const int nv = mesh.num_vertices();
  const int nf = mesh.num_faces();

  // Outgoing half-edges per vertex; u->v lies on the boundary when no face holds v->u. With
  // bounded vertex degree the twin search is O(1) per half-edge, so the whole pass is O(V + F).
  std::vector<int> offsets(nv + 1, 0);
  for (const auto& t : mesh.faces)
    for (int k = 0; k < 3; ++k) ++offsets[t[k] + 1];
  for (int v = 0; v < nv; ++v) offsets[v + 1] += offsets[v];
  std::vector<int> heads(static_cast<std::size_t>(nf) * 3);
  {
    std::vector<int> cursor(offsets.begin(), offsets.end() - 1);
    for (const auto& t : mesh.faces)
      for (int k = 0; k < 3; ++k) heads[cursor[t[k]]++] = t[(k + 1) % 3];
  }
  auto has_half_edge = [&](int u, int v) {
    for (int i = offsets[u]; i < offsets[u + 1]; ++i)
      if (heads[i] == v) return true;
    return false;
  };

  std::vector<int> next(nv, -1);
  for (int u = 0; u < nv; ++u)
    for (int i = offsets[u]; i < offsets[u + 1]; ++i)
      if (!has_half_edge(heads[i], u)) next[u] = heads[i];

  // Walk every loop once; keep the longest (a disk has exactly one). The step bound guards
  // against a non-manifold boundary vertex, where `next` is not a permutation.
  std::vector<char> visited(nv, 0);
  std::vector<int> best, loop;
  for (int start = 0; start < nv; ++start) {
    if (next[start] < 0 || visited[start]) continue;
    loop.clear();
    for (int v = start; v >= 0 && !visited[v] && static_cast<int>(loop.size()) <= nv; v = next[v]) {
      visited[v] = 1;
      loop.push_back(v);
    }
    if (loop.size() > best.size()) best.swap(loop);
  }
  return best;
}

std::vector<double> face_areas(const TriMesh& mesh) {
  std::vector<double> area(mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& t = mesh.faces[f];
    const Eigen::Vector3d& p = mesh.positions[t[0]];
    area[f] = 0.5 * (mesh.positions[t[1]] - p).cross(mesh.positions[t[2]] - p).norm();
  }
  return area;
}

std::vector<double> vertex_areas(const TriMesh& mesh) {
  const std::vector<double> fa = face_areas(mesh);
  std::vector<double> area(mesh.positions.size(), 0.0);
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (int v : mesh.faces[f]) area[v] += fa[f] / 3.0;
  return area;
}

}  // namespace otquad
