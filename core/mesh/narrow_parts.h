#pragma once
// Parts of a scan narrower than its elements: a jagged crop's peninsulas and fringes. A map onto
// a convex domain squeezes each such part exponentially in its length over its width, and the OT
// must then undo a squeeze no quad of the requested size can resolve anyway.
#include <optional>

#include "core/mesh/boundary_trim.h"
#include "core/mesh/tri_mesh.h"

namespace otquad {

// A morphological opening of the disk `mesh` by half of `width`, distances being shortest paths
// over the edges: erosion to the vertices at least width / 2 from the boundary, then dilation to
// those within width / 2 of them; a face with a corner left out goes, and the largest
// edge-connected piece of the rest stays. So a part narrower than `width` goes, and about one ring
// of faces along the rest of the boundary (the distances come in whole edges), more at convex
// corners. Empty when nothing would go, or when what remains is not a topological disk (the
// caller then keeps the mesh as it was).
std::optional<BoundaryTrim> trim_narrow_parts(const TriMesh& mesh, double width);

}  // namespace otquad
