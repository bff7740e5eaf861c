#include "tests/support/procedural_meshes.h"

#include <cmath>
#include <vector>

namespace otquad::testing {

TriMesh height_field_mesh(int nx, int ny, double width, double height,
                          const std::function<double(double, double)>& height_field) {
  TriMesh mesh;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = width * i / nx, y = height * j / ny;
      mesh.positions.emplace_back(x, y, height_field ? height_field(x, y) : 0.0);
    }
  auto id = [nx](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      // Alternate the diagonal so no vertex is favoured.
      if ((i + j) % 2 == 0) {
        mesh.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
        mesh.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
      } else {
        mesh.faces.push_back({id(i, j), id(i + 1, j), id(i, j + 1)});
        mesh.faces.push_back({id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
      }
    }
  return mesh;
}

std::array<std::vector<int>, 4> grid_sides(int nx, int ny) {
  auto id = [nx](int i, int j) { return j * (nx + 1) + i; };
  std::array<std::vector<int>, 4> sides;
  for (int i = 0; i <= nx; ++i) sides[0].push_back(id(i, 0));
  for (int j = 0; j <= ny; ++j) sides[1].push_back(id(nx, j));
  for (int i = nx; i >= 0; --i) sides[2].push_back(id(i, ny));
  for (int j = ny; j >= 0; --j) sides[3].push_back(id(0, j));
  return sides;
}

TriMesh grid_mesh(int nx, int ny, double width, double height) {
  return height_field_mesh(nx, ny, width, height, {});
}

TriMesh disk_mesh(int rings) {
  TriMesh mesh;
  mesh.positions.emplace_back(0, 0, 0);
  // ring_start[r] = id of the first vertex of ring r (ring 0 is the centre).
  std::vector<int> ring_start{0};
  for (int r = 1; r <= rings; ++r) {
    ring_start.push_back(mesh.num_vertices());
    const int count = 6 * r;
    for (int k = 0; k < count; ++k) {
      const double t = 2 * M_PI * k / count;
      mesh.positions.emplace_back(double(r) / rings * std::cos(t), double(r) / rings * std::sin(t), 0);
    }
  }
  // Between ring r-1 (6(r-1) vertices) and ring r (6r vertices): each of the 6 sectors has
  // r outer and r-1 inner vertices (plus the shared sector boundary).
  for (int r = 1; r <= rings; ++r) {
    const int outer = 6 * r, inner = std::max(1, 6 * (r - 1));
    auto o = [&](int k) { return ring_start[r] + (k % outer); };
    auto in = [&](int k) { return r == 1 ? 0 : ring_start[r - 1] + (k % inner); };
    for (int s = 0; s < 6; ++s) {
      for (int k = 0; k < r; ++k) {
        const int ok = s * r + k;             // outer index
        const int ik = s * (r - 1) + k;       // inner index
        mesh.faces.push_back({in(ik), o(ok), o(ok + 1)});
        if (k < r - 1) mesh.faces.push_back({in(ik), o(ok + 1), in(ik + 1)});
      }
    }
  }
  return mesh;
}

PolygonSoup grid_with_peninsula(int n, int width, int length) {
  PolygonSoup soup;
  const double h = 1.0 / n;
  auto add = [&](double x, double y) {
    soup.positions.emplace_back(x, y, 0.1 * std::sin(2.0 * x) * std::cos(1.5 * y));
    return soup.num_vertices() - 1;
  };
  auto triangle = [&](int a, int b, int c) {
    for (int v : {a, b, c}) soup.face_indices.push_back(v);
    soup.face_offsets.push_back(static_cast<int>(soup.face_indices.size()));
  };
  auto square = [&](int a, int b, int c, int d) { triangle(a, b, c), triangle(a, c, d); };  // a b c d ccw
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) add(i * h, j * h);
  auto id = [n](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) square(id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
  std::vector<int> row;
  for (int i = 0; i <= width; ++i) row.push_back(id(n / 2 + i, n));
  for (int k = 1; k <= length; ++k) {
    std::vector<int> next;
    for (int i = 0; i <= width; ++i) next.push_back(add((n / 2 + i) * h, 1 + k * h));
    for (int i = 0; i < width; ++i) square(row[i], row[i + 1], next[i + 1], next[i]);
    row = std::move(next);
  }
  return soup;
}


}  // namespace otquad::testing
