#pragma once
// Small meshes built in code, for tests whose answer is known.
#include <array>
#include <functional>
#include <vector>

#include "core/mesh/tri_mesh.h"

namespace otquad::testing {

// An nx x ny grid of squares on [0, width] x [0, height] (z = 0), each square split into two
// counter-clockwise triangles. Vertex (i, j) has id j * (nx + 1) + i.
TriMesh grid_mesh(int nx, int ny, double width, double height);

// grid_mesh's four sides as vertex ids, counter-clockwise from corner (0, 0), each from its
// first corner to its last.
std::array<std::vector<int>, 4> grid_sides(int nx, int ny);

// The same grid lifted to z = height_field(x, y).
TriMesh height_field_mesh(int nx, int ny, double width, double height,
                          const std::function<double(double, double)>& height_field);

// An n x n grid of squares on [0, 1]^2 with a strip `width` squares wide and `length` long
// standing on the middle of its top edge, each square split into two counter-clockwise
// triangles; z is a gentle wave so the surface is not flat.
PolygonSoup grid_with_peninsula(int n, int width, int length);

// A flat unit disk: `rings` concentric rings, ring r with 6 r vertices, plus the centre.
TriMesh disk_mesh(int rings);

}  // namespace otquad::testing
