#include "core/conformal/disk_sides.h"

#include <algorithm>
#include <string>

#include "core/common/errors.h"

namespace otquad::conformal_detail {

namespace {

std::string corner_list(const std::array<int, 4>& c) {
  return std::to_string(c[0]) + "," + std::to_string(c[1]) + "," + std::to_string(c[2]) + "," +
         std::to_string(c[3]);
}

}  // namespace

bool DiskSides::share_side(int a, int b) const {
  auto sides_of = [&](int v, int out[2]) {
    const int r = role[v];
    if (r < 0) return 0;
    if (r < 4) {
      out[0] = r;
      return 1;
    }
    out[0] = r - 4;
    out[1] = (r - 4 + 3) % 4;  // corner k closes side k-1 and opens side k
    return 2;
  };
  int sa[2], sb[2];
  const int na = sides_of(a, sa), nb = sides_of(b, sb);
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nb; ++j)
      if (sa[i] == sb[j]) return true;
  return false;
}

DiskSides make_disk_sides(int num_vertices, const std::vector<int>& loop, const std::array<int, 4>& corners) {
  const int n = static_cast<int>(loop.size());
  if (n < 4)
    throw InputError("invalid-corners", "the boundary has " + std::to_string(n) +
                                            " vertices; four distinct corners need at least 4");
  std::vector<int> position(num_vertices, -1);
  for (int i = 0; i < n; ++i) position[loop[i]] = i;
  std::array<int, 4> pos{};
  for (int k = 0; k < 4; ++k) {
    const int c = corners[k];
    if (c < 0 || c >= num_vertices)
      throw InputError("invalid-corners", "corner " + std::to_string(k) + " is vertex " + std::to_string(c) +
                                              ", which does not exist (the mesh has " +
                                              std::to_string(num_vertices) + " vertices)");
    if (position[c] < 0)
      throw InputError("invalid-corners", "corner " + std::to_string(k) + " is vertex " + std::to_string(c) +
                                              ", which is not on the boundary");
    for (int j = 0; j < k; ++j)
      if (corners[j] == c)
        throw InputError("invalid-corners", "vertex " + std::to_string(c) + " is given twice as a corner");
    pos[k] = position[c];
  }
  // Loop order: the offsets from corner 0 along the loop must increase.
  for (int k = 1; k < 3; ++k) {
    const int a = (pos[k] - pos[0] + n) % n, b = (pos[k + 1] - pos[0] + n) % n;
    if (a >= b)
      throw InputError("invalid-corners",
                       "corners " + corner_list(corners) + " are not in boundary loop order (vertex " +
                           std::to_string(corners[k + 1]) + " comes before vertex " + std::to_string(corners[k]) +
                           " going from vertex " + std::to_string(corners[0]) +
                           " with the surface on the left); give them counter-clockwise");
  }

  DiskSides s;
  s.corners = corners;
  s.loop.resize(n);
  for (int i = 0; i < n; ++i) s.loop[i] = loop[(pos[0] + i) % n];
  for (int k = 0; k < 4; ++k) s.corner_position[k] = (pos[k] - pos[0] + n) % n;
  s.role.assign(num_vertices, -1);
  for (int k = 0; k < 4; ++k) {
    const int begin = s.corner_position[k];
    const int end = k == 3 ? n : s.corner_position[k + 1];
    for (int i = begin; i <= end; ++i) s.sides[k].push_back(s.loop[i % n]);
    for (int i = begin + 1; i < end; ++i) s.role[s.loop[i]] = k;
    s.role[corners[k]] = 4 + k;
  }
  return s;
}

void extend_roles(DiskSides& sides, int num_vertices) { sides.role.resize(num_vertices, -1); }

}  // namespace otquad::conformal_detail
