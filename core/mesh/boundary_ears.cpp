#include "core/mesh/boundary_ears.h"

#include <algorithm>

#include "core/mesh/topology.h"

namespace otquad {

BoundaryTrim trim_boundary_ears(const TriMesh& mesh, const std::vector<int>& keep) {
  const int n = mesh.num_vertices(), m = mesh.num_faces();
  const VertexFaces incident = vertex_faces(mesh);
  std::vector<int> face_count(n);
  std::vector<char> removed_face(m, 0);
  std::vector<char> kept(n, 0);
  for (int v : keep)
    if (v >= 0 && v < n) kept[v] = 1;
  for (int v = 0; v < n; ++v) face_count[v] = incident.offsets[v + 1] - incident.offsets[v];
  auto live_face_of = [&](int v) {
    for (int e = incident.offsets[v]; e < incident.offsets[v + 1]; ++e)
      if (!removed_face[incident.faces[e]]) return incident.faces[e];
    return -1;
  };
  // Live faces on edge (a, b): those of a's that also hold b.
  auto faces_on_edge = [&](int a, int b) {
    int count = 0;
    for (int e = incident.offsets[a]; e < incident.offsets[a + 1]; ++e) {
      const int f = incident.faces[e];
      if (removed_face[f]) continue;
      const auto& t = mesh.faces[f];
      count += (t[0] == b || t[1] == b || t[2] == b) ? 1 : 0;
    }
    return count;
  };
  std::vector<int> stack;
  for (int v = 0; v < n; ++v)
    if (face_count[v] == 1) stack.push_back(v);
  while (!stack.empty()) {
    const int v = stack.back();
    stack.pop_back();
    if (face_count[v] != 1 || kept[v]) continue;
    const int f = live_face_of(v);
    const auto& t = mesh.faces[f];
    const int k = t[0] == v ? 0 : t[1] == v ? 1 : 2;
    const int a = t[(k + 1) % 3], b = t[(k + 2) % 3];
    if (faces_on_edge(a, b) < 2) continue;  // no interior edge: the triangle is all that is left
    removed_face[f] = 1;
    for (int w : t) --face_count[w];
    for (int w : {a, b})
      if (face_count[w] == 1) stack.push_back(w);
  }
  return keep_faces(mesh, removed_face);
}

}  // namespace otquad
