#pragma once
// Boundary "ears" of ragged scans: a boundary vertex with a single triangle. A strip one triangle
// wide along a ragged crop is a chain of them, and a map onto a convex domain squeezes such a
// strip exponentially in its length (all its vertices lie on one side of the domain), below double
// precision on the ragged crops of bench/make_scan_variants.py.
#include <vector>

#include "core/mesh/boundary_trim.h"
#include "core/mesh/tri_mesh.h"

namespace otquad {

// Removes ears one at a time until none is left, so a strip one triangle wide goes whole, tip
// first: the ear's triangle and vertex go, the triangle's third edge becomes boundary, so what
// remains is a disk again. An ear whose triangle has no interior edge (the last triangle) stays,
// as do ears at the vertices in `keep`. On a disk without ears returns the mesh unchanged
// (old_vertex the identity).
BoundaryTrim trim_boundary_ears(const TriMesh& mesh, const std::vector<int>& keep = {});

}  // namespace otquad
