#pragma once
// Connectivity queries on a manifold, consistently oriented triangle mesh.
#include <array>
#include <vector>

#include "core/mesh/tri_mesh.h"

namespace otquad {

struct EdgeTopology {
  std::vector<std::array<int, 2>> edge_vertices;  // #E, (a, b) with a < b
  std::vector<std::array<int, 3>> face_edges;     // #F, edge opposite corner k of the face
  std::vector<std::array<int, 2>> edge_faces;     // #E, incident faces; [1] == -1 on the boundary
};

// Edges sorted by (a, b); edge_faces lists the lower face id first. Built by bucketing on the
// smaller vertex: O(V + F) for bounded vertex degree.

EdgeTopology build_edge_topology(const TriMesh& mesh);

// Boundary vertices of a disk in loop order, oriented so the surface lies to the left (the order
// of the face's own edges). Empty for a closed mesh; with several loops, the longest one.
// O(V + F) for bounded vertex degree.
std::vector<int> boundary_loop(const TriMesh& mesh);

// The boundary edges along a loop of boundary vertices, each vertex once (boundary_loop's, or a
// disk's sides joined end to end): out[i] is the id in `topology` of the edge (loop[i], loop[i + 1]), the last
// closing the loop; -1 where those two vertices share no boundary edge. O(V + E).
std::vector<int> loop_edges(const EdgeTopology& topology, const std::vector<int>& loop, int num_vertices);

// Incident faces per vertex in compressed rows: the faces of v are faces[offsets[v] ..
// offsets[v + 1]), ascending.
struct VertexFaces {
  std::vector<int> offsets, faces;
};
VertexFaces vertex_faces(const TriMesh& mesh);

// Neighbours per vertex along the edges of `topology`, in compressed rows: those of v are
// neighbours[offsets[v] .. offsets[v + 1]).
struct VertexNeighbours {
  std::vector<int> offsets, neighbours;
};
VertexNeighbours vertex_neighbours(const EdgeTopology& topology, int num_vertices);

// Per-face area and per-vertex area (one third of the incident faces' areas).
std::vector<double> face_areas(const TriMesh& mesh);
std::vector<double> vertex_areas(const TriMesh& mesh);

}  // namespace otquad
