// Pull-back of a regular grid on the parameter rectangle onto the surface (algorithm.md, D).
//
// Interior nodes are located by rasterising the parameter triangles: each triangle visits the
// grid nodes inside its bounding box, O(#triangles + #nodes) in total, and each node keeps the
// triangle where it lies deepest (largest minimum barycentric). The choice is an atomic max on
// a packed (score, triangle) key, so the result does not depend on the order in which parallel
// tasks run. Point walking would be cheaper per query but breaks on folded parameterisations;
// a bucket grid is only built for the rare nodes no triangle contains.
//
// Border nodes are interpolated along the sorted side vertices instead, so they lie exactly on
// the surface's boundary polyline and neighbouring patches (or a CAE user's boundary
// conditions) see the true boundary; the four grid corners are the corner vertices themselves.
#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/common/errors.h"
#include "core/common/timer.h"
#include "core/quad/param_locator.h"
#include "core/quad/quad_mesh.h"

namespace otquad {

std::array<int, 2> grid_resolution(int target_count, double aspect) {
  if (!(aspect > 0) || !std::isfinite(aspect))
    throw InputError("bad-aspect", "grid_resolution: aspect ratio must be positive and finite, got " +
                                       std::to_string(aspect));
  const double n = std::max(1, target_count);
  const int nx = std::max(1, static_cast<int>(std::lround(std::sqrt(n * aspect))));
  const int ny = std::max(1, static_cast<int>(std::lround(n / nx)));
  return {nx, ny};
}

namespace {

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Monotone map of a float's bit pattern to an unsigned integer (order preserving), so that
// (score, triangle) packs into one 64-bit key for an atomic max. Single precision is ample to
// rank candidates; exact ties fall to the lower triangle id.
std::uint64_t pack_key(double score, int triangle) {
  std::uint32_t bits = std::bit_cast<std::uint32_t>(static_cast<float>(score));
  bits = (bits & 0x80000000u) ? ~bits : (bits | 0x80000000u);
  return (std::uint64_t{bits} << 32) | (0xFFFFFFFFu - static_cast<std::uint32_t>(triangle));
}
int key_triangle(std::uint64_t key) { return static_cast<int>(0xFFFFFFFFu - (key & 0xFFFFFFFFu)); }

void atomic_max(std::uint64_t& target, std::uint64_t value) {
  std::atomic_ref<std::uint64_t> ref(target);
  std::uint64_t current = ref.load(std::memory_order_relaxed);
  while (current < value && !ref.compare_exchange_weak(current, value, std::memory_order_relaxed)) {
  }
}

void check_inputs(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv, const Box2& domain,
                  const std::array<std::vector<int>, 4>& sides, int nx, int ny) {
  if (nx < 1 || ny < 1)
    throw InputError("bad-resolution", "pull_back_grid: grid resolution must be at least 1 x 1, got " +
                                           std::to_string(nx) + " x " + std::to_string(ny));
  if (!(domain.width() > 0) || !(domain.height() > 0) || !std::isfinite(domain.area()))
    throw InputError("bad-domain", "pull_back_grid: the domain rectangle is empty or not finite");
  if (uv.size() != mesh.positions.size())
    throw InputError("uv-size", "pull_back_grid: " + std::to_string(uv.size()) +
                                    " parameter positions for " + std::to_string(mesh.num_vertices()) +
                                    " vertices");
  for (size_t v = 0; v < uv.size(); ++v)
    if (!uv[v].allFinite())
      throw InputError("uv-not-finite", "pull_back_grid: vertex " + std::to_string(v) +
                                            " has a non-finite parameter position");
  if (mesh.faces.empty()) throw InputError("empty-mesh", "pull_back_grid: the mesh has no faces");
  const int nv = mesh.num_vertices();
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int v : mesh.faces[f])
      if (v < 0 || v >= nv)
        throw InputError("bad-face-index", "pull_back_grid: face " + std::to_string(f) +
                                               " refers to vertex " + std::to_string(v) +
                                               " of " + std::to_string(nv));
  for (int k = 0; k < 4; ++k) {
    const auto& side = sides[k];
    if (side.size() < 2)
      throw InputError("bad-sides", "pull_back_grid: side " + std::to_string(k) +
                                        " has fewer than 2 vertices");
    for (int v : side)
      if (v < 0 || v >= nv)
        throw InputError("bad-sides", "pull_back_grid: side " + std::to_string(k) +
                                          " refers to vertex " + std::to_string(v));
    if (side.back() != sides[(k + 1) % 4].front())
      throw InputError("bad-sides", "pull_back_grid: side " + std::to_string(k) + " ends at vertex " +
                                        std::to_string(side.back()) + " but side " +
                                        std::to_string((k + 1) % 4) + " starts at vertex " +
                                        std::to_string(sides[(k + 1) % 4].front()));
  }
}

// Distance along side k from corner k, for a point of that side.
double along_side(const Box2& d, int k, const Eigen::Vector2d& p) {
  switch (k) {
    case 0: return p.x() - d.lo.x();
    case 1: return p.y() - d.lo.y();
    case 2: return d.hi.x() - p.x();
    default: return d.hi.y() - p.y();
  }
}

}  // namespace

QuadMesh pull_back_grid(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv,
                        const Box2& domain, const std::array<std::vector<int>, 4>& sides, int nx,
                        int ny, PullbackStats* stats) {
  const Timer timer;
  check_inputs(mesh, uv, domain, sides, nx, ny);
  const int num_faces = mesh.num_faces();
  const int row = nx + 1;
  const size_t num_nodes = static_cast<size_t>(row) * (ny + 1);
  const double hx = domain.width() / nx, hy = domain.height() / ny;

  QuadMesh out;
  out.nx = nx;
  out.ny = ny;
  // Grid coordinates; the last line is the domain's side itself, not lo + n * h (rounding).
  std::vector<double> xs(row), ys(ny + 1);
  for (int i = 0; i <= nx; ++i) xs[i] = i == nx ? domain.hi.x() : domain.lo.x() + i * hx;
  for (int j = 0; j <= ny; ++j) ys[j] = j == ny ? domain.hi.y() : domain.lo.y() + j * hy;
  out.params.resize(num_nodes);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) out.params[static_cast<size_t>(j) * row + i] = {xs[i], ys[j]};

  // 1. Rasterise: every node (border ones too, for node_triangle) keeps its deepest triangle.
  // Also count the parameter orientation of the triangles: see the quad orientation below.
  std::vector<std::uint64_t> best(num_nodes, 0);
  std::atomic<long> positive{0}, negative{0};
  tbb::parallel_for(tbb::blocked_range<int>(0, num_faces, 2048), [&](const tbb::blocked_range<int>& r) {
    long pos = 0, neg = 0;
    for (int f = r.begin(); f != r.end(); ++f) {
      const auto& face = mesh.faces[f];
      const Eigen::Vector2d &a = uv[face[0]], &b = uv[face[1]], &c = uv[face[2]];
      const double orient = cross2(b - a, c - a);
      pos += orient > 0;
      neg += orient < 0;
      const Eigen::Vector2d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
      // Index range of the nodes in the bounding box, widened by a hair for nodes on its edge.
      const double slack = 1e-9;
      auto first = [slack](double offset, double h, int n) {
        return static_cast<int>(std::clamp(std::ceil(offset / h - slack), 0.0, n + 1.0));
      };
      auto last = [slack](double offset, double h, int n) {
        return static_cast<int>(std::clamp(std::floor(offset / h + slack), -1.0, double(n)));
      };
      const int i0 = first(lo.x() - domain.lo.x(), hx, nx), i1 = last(hi.x() - domain.lo.x(), hx, nx);
      const int j0 = first(lo.y() - domain.lo.y(), hy, ny), j1 = last(hi.y() - domain.lo.y(), hy, ny);
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          std::array<double, 3> bary{};
          if (!param_barycentric(a, b, c, {xs[i], ys[j]}, bary)) continue;
          const double score = std::min({bary[0], bary[1], bary[2]});
          if (score >= -kParamBaryTolerance) atomic_max(best[static_cast<size_t>(j) * row + i], pack_key(score, f));
        }
    }
    positive += pos;
    negative += neg;
  });

  // 2. Interior positions by barycentric interpolation; uncovered nodes take the nearest triangle.
  out.nodes.resize(num_nodes);
  out.node_triangle.resize(num_nodes);
  std::vector<size_t> missing;
  for (size_t n = 0; n < num_nodes; ++n)
    if (best[n] == 0) missing.push_back(n);
  auto interpolate = [&](size_t n, int f, const std::array<double, 3>& bary) {
    const auto& face = mesh.faces[f];
    out.node_triangle[n] = f;
    out.nodes[n] = bary[0] * mesh.positions[face[0]] + bary[1] * mesh.positions[face[1]] +
                   bary[2] * mesh.positions[face[2]];
  };
  tbb::parallel_for(tbb::blocked_range<size_t>(0, num_nodes, 4096), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t n = r.begin(); n != r.end(); ++n) {
      if (best[n] == 0) continue;
      const int f = key_triangle(best[n]);
      const auto& face = mesh.faces[f];
      std::array<double, 3> bary{};
      param_barycentric(uv[face[0]], uv[face[1]], uv[face[2]], out.params[n], bary);
      // Within tolerance of the triangle: clamp so the node stays on the surface patch.
      for (double& l : bary) l = std::max(l, 0.0);
      const double sum = bary[0] + bary[1] + bary[2];
      for (double& l : bary) l /= sum;
      interpolate(n, f, bary);
    }
  });
  if (!missing.empty()) {
    // Only the nearest search: the rasterisation already showed no triangle holds these nodes.
    const ParamLocator locator(mesh, uv);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, missing.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t m = r.begin(); m != r.end(); ++m) {
        const ParamLocation where = locator.nearest(out.params[missing[m]]);
        interpolate(missing[m], where.triangle, where.bary);
      }
    });
  }

  // 3. Border nodes on the boundary polyline: 1D search in the side's vertices, which are
  // ordered from corner k to corner k+1 (checked: the search needs monotone coordinates).
  for (int k = 0; k < 4; ++k) {
    const auto& side = sides[k];
    std::vector<double> s(side.size());
    for (size_t m = 0; m < side.size(); ++m) {
      s[m] = along_side(domain, k, uv[side[m]]);
      if (m > 0 && s[m] < s[m - 1])
        throw InputError("side-order", "pull_back_grid: side " + std::to_string(k) + " vertex " +
                                           std::to_string(side[m]) + " lies before its predecessor " +
                                           std::to_string(side[m - 1]) + " along the side");
    }
    // Grid nodes of side k, from corner k to corner k+1, as (i, j) steps.
    const int count = (k % 2 == 0) ? nx : ny;
    for (int t = 1; t < count; ++t) {
      int i = 0, j = 0;
      switch (k) {
        case 0: i = t, j = 0; break;
        case 1: i = nx, j = t; break;
        case 2: i = nx - t, j = ny; break;
        default: i = 0, j = ny - t; break;
      }
      const size_t n = static_cast<size_t>(j) * row + i;
      const double target = along_side(domain, k, out.params[n]);
      const size_t hit = std::upper_bound(s.begin(), s.end(), target) - s.begin();
      const size_t m = std::clamp<size_t>(hit, 1, s.size() - 1) - 1;
      const double len = s[m + 1] - s[m];
      const double t01 = len > 0 ? std::clamp((target - s[m]) / len, 0.0, 1.0) : 0.0;
      out.nodes[n] = (1 - t01) * mesh.positions[side[m]] + t01 * mesh.positions[side[m + 1]];
    }
    const size_t corner_node = k == 0 ? 0 : k == 1 ? nx : k == 2 ? num_nodes - 1 : static_cast<size_t>(ny) * row;
    out.nodes[corner_node] = mesh.positions[side.front()];
  }

  // 4. Quads, counter-clockwise in the parameter domain. The parameterisation preserves the
  // input orientation (its triangles are counter-clockwise in uv, as in 3D), so these quads are
  // oriented like the input surface. Should the map reverse orientation instead (most uv
  // triangles clockwise: the sides were listed against the mesh's boundary direction), the
  // quads are reversed so they still agree with the input normals.
  const bool reversed = negative.load() > positive.load();
  out.quads.resize(static_cast<size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int v00 = j * row + i, v10 = v00 + 1, v11 = v10 + row, v01 = v00 + row;
      out.quads[static_cast<size_t>(j) * nx + i] =
          reversed ? std::array<int, 4>{v00, v01, v11, v10} : std::array<int, 4>{v00, v10, v11, v01};
    }

  if (stats) {
    stats->nodes_outside = static_cast<int>(missing.size());
    stats->seconds = timer.seconds();
  }
  return out;
}

}  // namespace otquad
