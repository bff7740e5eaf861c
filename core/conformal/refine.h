#pragma once
// Splits the elements a rectangle cannot hold: boundary "ears" (a non-corner boundary vertex with a
// single triangle would need that triangle's angle to be pi) and interior chords (an interior edge
// whose two endpoints lie on one side would bound a zero-area region). Each is removed by splitting
// an interior edge at its midpoint, which keeps the surface unchanged.
#include <array>
#include <vector>

#include "core/conformal/disk_sides.h"
#include "core/mesh/topology.h"
#include "core/mesh/tri_mesh.h"

namespace otquad::conformal_detail {

struct RefineResult {
  int split_ears = 0, split_chords = 0;
  std::vector<std::array<int, 2>> added_vertex_parents;  // new vertex n0 + k = midpoint of parents[k]
};

// Modifies `mesh` in place (vertices appended, split faces replaced in place plus appended) and
// extends `sides.role` for the new (interior) vertices.
RefineResult split_ears_and_chords(TriMesh& mesh, DiskSides& sides);

struct EdgeSplit {
  int a = 0, b = 0;  // the edge's vertices (interior or boundary edge)
  double t = 0.5;    // new vertex at (1 - t) a + t b
};

// Splits each listed edge that still exists (a repeated edge is split once). Returns the parents of
// the appended vertices; their t values are appended to `weights` when given. The caller rebuilds
// the sides when a boundary edge was split.
std::vector<std::array<int, 2>> split_edges(TriMesh& mesh, const std::vector<EdgeSplit>& splits,
                                            std::vector<double>* weights);

// For each (face, corner) nearly flat in the conformal metric (`lengths` per edge of `topology`):
// the split of the edge opposite that corner where the corner projects onto it, clamped away from
// the ends. It gives the conformal factor room to vary across the old triangle.
std::vector<EdgeSplit> flat_corner_splits(const TriMesh& mesh, const EdgeTopology& topology,
                                          const std::vector<std::array<int, 2>>& flat_corners,
                                          const std::vector<double>& lengths);

// build_edge_topology(mesh) from `old`, the topology of the mesh before splits whose faces were
// `old_faces` (split_ears_and_chords and split_edges only append vertices and faces and rewrite
// split faces in place): the edges of unchanged faces keep their faces and are renumbered, only
// the changed faces' edges are looked at. The same arrays as a rebuild, in a few linear passes
// instead of the bucket sort (0.18-0.22 s at 221k vertices, load 4-5).
EdgeTopology refreshed_topology(const EdgeTopology& old, const std::vector<std::array<int, 3>>& old_faces,
                                const TriMesh& mesh);

}  // namespace otquad::conformal_detail
