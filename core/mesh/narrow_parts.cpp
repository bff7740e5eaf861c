#include "core/mesh/narrow_parts.h"

#include <functional>
#include <limits>
#include <queue>

#include "core/mesh/topology.h"
#include "core/mesh/validate.h"

namespace otquad {
namespace {

// Per vertex, the shortest path over the edges (3D lengths) from any of `sources`. Written here: a
// binary-heap Dijkstra is a dozen lines, and the graph is the edge list already at hand.
std::vector<double> edge_distances(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<int>& sources) {
  const int n = mesh.num_vertices();
  const VertexNeighbours adjacent = vertex_neighbours(topology, n);
  std::vector<double> distance(n, std::numeric_limits<double>::infinity());
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
  for (int s : sources) distance[s] = 0, queue.push({0.0, s});
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > distance[v]) continue;
    for (int i = adjacent.offsets[v]; i < adjacent.offsets[v + 1]; ++i) {
      const int w = adjacent.neighbours[i];
      const double through = d + (mesh.positions[v] - mesh.positions[w]).norm();
      if (through < distance[w]) distance[w] = through, queue.push({through, w});
    }
  }
  return distance;
}

// Flags every face but those of the largest edge-connected piece of the faces `removed` leaves.
std::vector<char> largest_piece(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<char>& removed) {
  const int m = mesh.num_faces();
  std::vector<int> piece(m, -1);
  int best = -1;
  long best_size = 0;
  for (int seed = 0; seed < m; ++seed) {
    if (removed[seed] || piece[seed] >= 0) continue;
    long size = 0;
    std::vector<int> stack{seed};
    piece[seed] = seed;
    while (!stack.empty()) {
      const int f = stack.back();
      stack.pop_back();
      ++size;
      for (int e : topology.face_edges[f])
        for (int g : topology.edge_faces[e])
          if (g >= 0 && !removed[g] && piece[g] < 0) piece[g] = seed, stack.push_back(g);
    }
    if (size > best_size) best = seed, best_size = size;
  }
  std::vector<char> out(m, 1);
  for (int f = 0; f < m; ++f)
    if (piece[f] == best) out[f] = 0;
  return out;
}

}  // namespace

std::optional<BoundaryTrim> trim_narrow_parts(const TriMesh& mesh, double width) {
  const EdgeTopology topology = build_edge_topology(mesh);
  const std::vector<int> boundary = boundary_loop(mesh);
  // Erosion by width / 2 (the centres: vertices at least that far from the boundary), then
  // dilation by as much (the vertices within width / 2 of a centre); a face goes when a corner is
  // left out. As path distances come in whole edges, a boundary vertex is seldom within reach, so
  // this also takes about one ring of faces off the boundary: it smooths a ragged boundary below a
  // quad's size, which is what lets its map through (jagged crops, BENCHMARKS.md: 22 folded quads
  // over 14 runs, against 36 with balls of each centre's own distance to the boundary, which keep
  // that ring).
  const double reach = 0.5 * width;
  const std::vector<double> to_boundary = edge_distances(mesh, topology, boundary);
  std::vector<int> centres;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (to_boundary[v] >= reach) centres.push_back(v);
  if (centres.empty()) return std::nullopt;  // narrower than `width` everywhere: nothing would be left
  const std::vector<double> to_centres = edge_distances(mesh, topology, centres);
  std::vector<char> removed(mesh.num_faces(), 0);
  bool any = false;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const auto& t = mesh.faces[f];
    if (to_centres[t[0]] > reach || to_centres[t[1]] > reach || to_centres[t[2]] > reach) removed[f] = 1, any = true;
  }
  if (!any) return std::nullopt;
  BoundaryTrim trim = keep_faces(mesh, largest_piece(mesh, topology, removed));
  if (!validate_mesh(to_polygon_soup(trim.mesh)).is_valid_disk()) return std::nullopt;
  return trim;
}

}  // namespace otquad
