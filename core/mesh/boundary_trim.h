#pragma once
// What a trim of a disk mesh's boundary leaves: the kept faces with their vertices compacted, and
// how much went.
#include <vector>

#include "core/mesh/tri_mesh.h"

namespace otquad {

struct BoundaryTrim {
  TriMesh mesh;                  // what remains, vertices compacted
  std::vector<int> old_vertex;   // vertex of `mesh` -> vertex of the input mesh
  int faces_removed = 0;
  double area_removed = 0;       // surface area of the removed faces
  double area_fraction = 0;      // of the input's area
};

// The faces of `mesh` not flagged in `removed_face` (per face), with the vertices they use.
BoundaryTrim keep_faces(const TriMesh& mesh, const std::vector<char>& removed_face);

}  // namespace otquad
