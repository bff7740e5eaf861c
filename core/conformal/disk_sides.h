#pragma once
// The boundary of a disk cut into four sides by four corner vertices.
#include <array>
#include <vector>

#include "core/mesh/tri_mesh.h"

namespace otquad::conformal_detail {

struct DiskSides {
  std::vector<int> loop;                  // boundary loop (interior on the left), starts at corners[0]
  std::array<int, 4> corners{};           // vertex ids
  std::array<int, 4> corner_position{};   // index of corners[k] in `loop` (increasing)
  std::array<std::vector<int>, 4> sides;  // side k: corners[k] .. corners[k+1], inclusive
  // Per vertex: -1 interior, 0..3 on side k (not a corner), 4 + k for corner k.
  std::vector<int> role;

  bool is_boundary(int v) const { return role[v] >= 0; }
  bool is_corner(int v) const { return role[v] >= 4; }
  // True when some closed side (corners included) holds both vertices.
  bool share_side(int a, int b) const;
};

// Throws InputError("invalid-corners") unless the corners are four distinct vertices of `loop`,
// in loop order (any rotation). `loop` as returned by boundary_loop.
DiskSides make_disk_sides(int num_vertices, const std::vector<int>& loop, const std::array<int, 4>& corners);

// Same sides after vertices were appended (interior vertices only: the boundary is unchanged).
void extend_roles(DiskSides& sides, int num_vertices);

}  // namespace otquad::conformal_detail
