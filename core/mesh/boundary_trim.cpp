#include "core/mesh/boundary_trim.h"

#include <numeric>

#include "core/mesh/topology.h"

namespace otquad {

BoundaryTrim keep_faces(const TriMesh& mesh, const std::vector<char>& removed_face) {
  const int n = mesh.num_vertices(), m = mesh.num_faces();
  const std::vector<double> areas = face_areas(mesh);
  BoundaryTrim out;
  std::vector<int> new_vertex(n, -1);
  for (int f = 0; f < m; ++f) {
    if (removed_face[f]) {
      ++out.faces_removed;
      out.area_removed += areas[f];
      continue;
    }
    for (int v : mesh.faces[f]) new_vertex[v] = 0;
  }
  const double total = std::accumulate(areas.begin(), areas.end(), 0.0);
  out.area_fraction = total > 0 ? out.area_removed / total : 0.0;
  for (int v = 0; v < n; ++v)
    if (new_vertex[v] == 0) new_vertex[v] = static_cast<int>(out.old_vertex.size()), out.old_vertex.push_back(v);
  out.mesh.positions.reserve(out.old_vertex.size());
  for (int v : out.old_vertex) out.mesh.positions.push_back(mesh.positions[v]);
  out.mesh.faces.reserve(m - out.faces_removed);
  for (int f = 0; f < m; ++f)
    if (!removed_face[f])
      out.mesh.faces.push_back({new_vertex[mesh.faces[f][0]], new_vertex[mesh.faces[f][1]], new_vertex[mesh.faces[f][2]]});
  return out;
}

}  // namespace otquad
