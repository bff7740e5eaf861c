#pragma once
// Parts of a scan narrower than its elements: a jagged crop's peninsulas and fringes. A map onto
// a convex domain squeezes each such part exponentially in its length over its width, and the OT
// must then undo a squeeze no quad of the requested size can resolve anyway.
#include <optional>

#include "core/mesh/boundary_trim.h"
#include "core/mesh/tri_mesh.h"

namespace otquad {

// A morphological opening of the disk `mesh` by balls of diameter `width`, distances being shortest
// paths over the edges: a face with a corner in no ball of at least that diameter inside the mesh
// goes, the largest edge-connected piece of the rest stays. So a part narrower than `width` goes,
// a wider part keeps its boundary, and a convex corner is rounded off as far as the balls do not
// reach into it. Empty when
// nothing would go, or when what remains is not a topological disk (the caller then keeps the
// mesh as it was).
std::optional<BoundaryTrim> trim_narrow_parts(const TriMesh& mesh, double width);

}  // namespace otquad
