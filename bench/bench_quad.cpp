// Quad extraction speed: pull-back of 20k and 100k quads from a ~103k-vertex procedural mesh
// (a height field whose parameterisation is a smooth bijective warp of the rectangle), quality
// measures, export per format, and the domain SVG (raster mode at this size); then the O-grid:
// template construction, ParamLocator build and queries, and the O-grid pull-back on a disk
// version of the same mesh (uv = the elliptical square-to-disk map, bijective with the boundary
// on the circle). Prints Markdown tables; each time is the best of `repeats` (the 100k template,
// seconds long, is built once).
//
// usage: bench_quad [repeats=7] [output-dir=/tmp]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "core/common/timer.h"
#include "core/quad/ogrid.h"
#include "core/quad/ogrid_pullback.h"
#include "core/quad/param_locator.h"
#include "core/quad/quad_mesh.h"
#include "render/svg.h"

using namespace otquad;

namespace {

struct Case {
  TriMesh mesh;
  std::vector<Eigen::Vector2d> uv;
  Box2 domain;
  std::array<std::vector<int>, 4> sides;
};

// (nx + 1) x (ny + 1) vertices on [0, w] x [0, h], lifted to a smooth height field; uv slides
// vertices inside and along the sides by up to 10% of the width/height.
Case make_case(int nx, int ny, double w, double h) {
  Case c;
  c.domain = {{0, 0}, {w, h}};
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = w * i / nx, y = h * j / ny;
      c.mesh.positions.emplace_back(x, y, 0.2 * std::sin(2 * M_PI * x / w) * std::cos(M_PI * y / h));
      const double sx = std::sin(M_PI * x / w), sy = std::sin(M_PI * y / h);
      const double u = x + 0.1 * w * sx * (1 + 0.5 * std::cos(M_PI * y / h));
      const double v = y + 0.1 * h * sy * (1 + 0.5 * std::sin(M_PI * x / w));
      c.uv.emplace_back(i == 0 || i == nx ? x : u, j == 0 || j == ny ? y : v);
    }
  auto id = [nx](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      c.mesh.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      c.mesh.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  for (int i = 0; i <= nx; ++i) c.sides[0].push_back(id(i, 0));
  for (int j = 0; j <= ny; ++j) c.sides[1].push_back(id(nx, j));
  for (int i = nx; i >= 0; --i) c.sides[2].push_back(id(i, ny));
  for (int j = ny; j >= 0; --j) c.sides[3].push_back(id(0, j));
  return c;
}

double best_of(int repeats, const std::function<void()>& run) {
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const Timer t;
    run();
    best = std::min(best, t.seconds());
  }
  return best;
}

struct DiskCase {
  TriMesh mesh;
  std::vector<Eigen::Vector2d> uv;
  std::vector<int> boundary;  // counter-clockwise
};

// (n + 1)^2 vertices on [-1, 1]^2 lifted to a smooth height field; uv = (x sqrt(1 - y^2/2),
// y sqrt(1 - x^2/2)), which puts the square's boundary exactly on the unit circle.
DiskCase make_disk_case(int n) {
  DiskCase c;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = -1 + 2.0 * i / n, y = -1 + 2.0 * j / n;
      c.mesh.positions.emplace_back(x, y, 0.2 * std::sin(M_PI * x) * std::cos(0.5 * M_PI * y));
      c.uv.emplace_back(x * std::sqrt(1 - 0.5 * y * y), y * std::sqrt(1 - 0.5 * x * x));
    }
  auto id = [n](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      c.mesh.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      c.mesh.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  for (int i = 0; i < n; ++i) c.boundary.push_back(id(i, 0));
  for (int j = 0; j < n; ++j) c.boundary.push_back(id(n, j));
  for (int i = n; i > 0; --i) c.boundary.push_back(id(i, n));
  for (int j = n; j > 0; --j) c.boundary.push_back(id(0, j));
  for (int v : c.boundary) c.uv[v].normalize();  // exactly on the circle, not to rounding
  return c;
}

void bench_ogrid(int repeats) {
  const DiskCase d = make_disk_case(320);
  std::printf("\nO-grid on the disk case: %d vertices, %d triangles\n\n", d.mesh.num_vertices(), d.mesh.num_faces());
  std::printf("| target | n x m | quads | template ms | area max/min | pull-back ms | outside | min SJ |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (int target : {1000, 20000, 100000}) {
    const auto [n, m] = ogrid_resolution(target);
    OGridTemplate g;
    const double build = best_of(target > 50000 ? 1 : repeats, [&] { g = make_ogrid(n, m); });
    const std::vector<double> areas = ogrid_cell_areas(g);
    const auto [lo, hi] = std::minmax_element(areas.begin(), areas.end());
    QuadMesh q;
    PullbackStats stats;
    const double pull = best_of(repeats, [&] { q = pull_back_ogrid(d.mesh, d.uv, d.boundary, g, 1.0, &stats); });
    const QuadQuality quality = measure_quad_quality(q);
    std::printf("| %d | %d x %d | %zu | %.1f | %.9f | %.2f | %d | %.3f |\n", target, n, m, q.quads.size(), 1e3 * build,
                *hi / *lo, 1e3 * pull, stats.nodes_outside, quality.scaled_jacobian.min);
  }
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.02, 1.02);
  std::vector<Eigen::Vector2d> queries(20000);
  for (auto& p : queries) p = {u(rng), u(rng)};
  const double build = best_of(repeats, [&] { const ParamLocator locator(d.mesh, d.uv); });
  const ParamLocator locator(d.mesh, d.uv);
  int inside = 0;
  const double query = best_of(repeats, [&] {
    inside = 0;
    for (const auto& p : queries) inside += locator.locate(p).inside;
  });
  std::printf("\nParamLocator on %d triangles: build %.1f ms, 20000 random queries in [-1.02, 1.02]^2 %.1f ms "
              "(%d inside the disk, the rest nearest-clamped)\n",
              d.mesh.num_faces(), 1e3 * build, 1e3 * query, inside);
}

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 7;
  const std::filesystem::path out_dir = argc > 2 ? argv[2] : "/tmp";
  const Case c = make_case(400, 256, 1.6, 1.0);
  std::printf("mesh: %d vertices, %d triangles; best of %d runs\n\n", c.mesh.num_vertices(),
              c.mesh.num_faces(), repeats);
  std::printf("| quads (nx x ny) | pull-back ms | outside | quality ms | min SJ | .obj ms | .vtk ms | .msh ms | .inp ms | .msh MB |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (int target : {20000, 100000}) {
    const auto [nx, ny] = grid_resolution(target, c.domain.width() / c.domain.height());
    QuadMesh q;
    PullbackStats stats;
    const double pull = best_of(repeats, [&] { q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, nx, ny, &stats); });
    QuadQuality quality;
    const double qual = best_of(repeats, [&] { quality = measure_quad_quality(q); });
    double write_ms[4];
    const char* ext[4] = {".obj", ".vtk", ".msh", ".inp"};
    for (int k = 0; k < 4; ++k) {
      const std::string path = (out_dir / ("bench_quad_" + std::to_string(target) + ext[k])).string();
      write_ms[k] = 1e3 * best_of(repeats, [&] { write_quad_mesh(path, q); });
    }
    const std::string msh = (out_dir / ("bench_quad_" + std::to_string(target) + ".msh")).string();
    const double mb = std::filesystem::file_size(msh) / 1e6;
    std::printf("| %zu (%d x %d) | %.2f | %d | %.2f | %.3f | %.1f | %.1f | %.1f | %.1f | %.1f |\n", q.quads.size(), nx,
                ny, 1e3 * pull, stats.nodes_outside, 1e3 * qual, quality.scaled_jacobian.min, write_ms[0],
                write_ms[1], write_ms[2], write_ms[3], mb);
    for (const char* e : ext)
      std::filesystem::remove(out_dir / ("bench_quad_" + std::to_string(target) + e));
  }

  // The domain picture of the 103k mesh (raster mode: > kSvgMaxTrianglePolygons triangles).
  const auto [nx, ny] = grid_resolution(20000, c.domain.width() / c.domain.height());
  const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, nx, ny);
  std::vector<double> rho;
  for (const auto& p : c.mesh.positions) rho.push_back(1 + 20 * std::exp(-8 * (p.head<2>() - Eigen::Vector2d(0.6, 0.5)).squaredNorm()));
  std::string svg;
  const double svg_s = best_of(repeats, [&] { svg = domain_svg(c.domain, q, c.uv, c.mesh.faces, rho); });
  std::printf("\ndomain_svg (%d triangles, %zu quads): %.1f ms, %.2f MB\n", c.mesh.num_faces(), q.quads.size(),
              1e3 * svg_s, svg.size() / 1e6);
  bench_ogrid(repeats);
  return 0;
}
