#pragma once
// The triangle mesh every stage works on: positions and consistently oriented triangles.
#include <array>
#include <vector>

#include <Eigen/Core>

namespace otquad {

struct TriMesh {
  std::vector<Eigen::Vector3d> positions;  // #V
  std::vector<std::array<int, 3>> faces;   // #F, vertex ids into positions, counter-clockwise

  int num_vertices() const { return static_cast<int>(positions.size()); }
  int num_faces() const { return static_cast<int>(faces.size()); }
};

// What a mesh file holds, before any check: polygons of any size, in file order.
struct PolygonSoup {
  std::vector<Eigen::Vector3d> positions;
  std::vector<int> face_offsets{0};  // #F+1; face f is face_indices[face_offsets[f] .. face_offsets[f+1])
  std::vector<int> face_indices;     // 0-based vertex ids as written (may be out of range: validation says so)

  int num_vertices() const { return static_cast<int>(positions.size()); }
  int num_faces() const { return static_cast<int>(face_offsets.size()) - 1; }
  int face_size(int f) const { return face_offsets[f + 1] - face_offsets[f]; }
};

}  // namespace otquad
