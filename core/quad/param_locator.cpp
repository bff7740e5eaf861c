// Point location by a uniform bucket grid. A triangle is listed in every cell its bounding box
// meets, so a point's own cell lists every triangle that can hold it: containment is one cell
// scan. The nearest-triangle fallback searches square rings of cells around the point's cell until
// no unvisited cell can hold anything closer; past a few rings (a point well outside the domain)
// it searches the boundary edges' own, coarser grid instead, as the fine grid would visit
// O((distance / cell)^2) empty cells (measured: 1.65 s for 20k queries up to 0.3 outside a unit
// disk of 205k triangles). Walking from a neighbour would be cheaper per query but is not robust
// on folded or degenerate parameterisations; the grid is.
#include "core/quad/param_locator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/common/errors.h"

namespace otquad {

namespace {

double min3(const std::array<double, 3>& l) { return std::min({l[0], l[1], l[2]}); }

void check_inputs(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv) {
  if (uv.size() != mesh.positions.size())
    throw InputError("uv-size", "ParamLocator: " + std::to_string(uv.size()) + " parameter positions for " +
                                    std::to_string(mesh.num_vertices()) + " vertices");
  for (size_t v = 0; v < uv.size(); ++v)
    if (!uv[v].allFinite())
      throw InputError("uv-not-finite",
                       "ParamLocator: vertex " + std::to_string(v) + " has a non-finite parameter position");
  if (mesh.faces.empty()) throw InputError("empty-mesh", "ParamLocator: the mesh has no faces");
  const int nv = mesh.num_vertices();
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int v : mesh.faces[f])
      if (v < 0 || v >= nv)
        throw InputError("bad-face-index", "ParamLocator: face " + std::to_string(f) + " refers to vertex " +
                                               std::to_string(v) + " of " + std::to_string(nv));
}

}  // namespace

double param_closest_on_triangle(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                                 const Eigen::Vector2d& p, std::array<double, 3>& out) {
  std::array<double, 3> inside;
  if (param_barycentric(a, b, c, p, inside) && min3(inside) >= 0) {
    out = inside;
    return 0.0;
  }
  const Eigen::Vector2d v[3] = {a, b, c};
  double best = std::numeric_limits<double>::infinity();
  for (int e = 0; e < 3; ++e) {
    const Eigen::Vector2d& s = v[e];
    const Eigen::Vector2d d = v[(e + 1) % 3] - s;
    const double len2 = d.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - s).dot(d) / len2, 0.0, 1.0) : 0.0;
    const double dist2 = (s + t * d - p).squaredNorm();
    if (dist2 < best) {
      best = dist2;
      out = {0, 0, 0};
      out[e] = 1 - t;
      out[(e + 1) % 3] = t;
    }
  }
  return best;
}

void ParamBuckets::build(const std::vector<std::array<Eigen::Vector2d, 2>>& boxes, double cells_per_item) {
  lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const auto& box : boxes) {
    lo = lo.cwiseMin(box[0]);
    hi = hi.cwiseMax(box[1]);
  }
  if (boxes.empty()) lo = hi = Eigen::Vector2d::Zero();
  const Eigen::Vector2d size = (hi - lo).cwiseMax(1e-300);
  const double side = std::max(std::sqrt(cells_per_item * boxes.size() + 1.0), 1.0);
  cell = std::max(size.x(), size.y()) / side;
  if (!(cell > 0)) cell = 1;
  n[0] = std::clamp(static_cast<int>(size.x() / cell) + 1, 1, 1 << 14);
  n[1] = std::clamp(static_cast<int>(size.y() / cell) + 1, 1, 1 << 14);
  std::vector<int> count(static_cast<size_t>(n[0]) * n[1] + 1, 0);
  auto each_cell = [&](const std::array<Eigen::Vector2d, 2>& box, auto&& visit) {
    const int i0 = index(box[0].x() - lo.x(), 0), i1 = index(box[1].x() - lo.x(), 0);
    const int j0 = index(box[0].y() - lo.y(), 1), j1 = index(box[1].y() - lo.y(), 1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) visit(j * n[0] + i);
  };
  for (const auto& box : boxes) each_cell(box, [&](int c) { ++count[c + 1]; });
  for (size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
  start = count;
  items.resize(count.back());
  for (int k = 0; k < static_cast<int>(boxes.size()); ++k) each_cell(boxes[k], [&](int c) { items[count[c]++] = k; });
}

int ParamBuckets::index(double offset, int axis) const {
  // Clamping in double before the cast: a far-away query must not overflow int.
  const double c = std::clamp(std::floor(offset / cell), 0.0, double(n[axis] - 1));
  return static_cast<int>(c);
}

namespace {

// Visits the cells of `grid` in square rings around p's cell, ring by ring, until done(r) says no
// cell outside ring r can matter or max_ring is passed. Returns whether done() stopped it.
template <class VisitCell, class Done>
bool ring_search(const ParamBuckets& grid, const Eigen::Vector2d& p, int max_ring, VisitCell&& visit, Done&& done) {
  const int ci = grid.index(p.x() - grid.lo.x(), 0), cj = grid.index(p.y() - grid.lo.y(), 1);
  for (int r = 0; r <= max_ring; ++r) {
    for (int j = cj - r; j <= cj + r; ++j) {
      if (j < 0 || j >= grid.n[1]) continue;
      const bool edge_row = (j == cj - r || j == cj + r);
      for (int i = ci - r; i <= ci + r; i += (edge_row ? 1 : 2 * std::max(r, 1))) {
        if (i < 0 || i >= grid.n[0]) continue;
        visit(j * grid.n[0] + i);
      }
    }
    // Every cell outside ring r is at least r cells away from p's cell (also for p outside the
    // grid, whose cell index is clamped).
    if (done(r)) return true;
  }
  return false;
}

// Rings searched in the triangles' grid before the boundary edges take over: past them a query
// is several triangle sizes outside, and the fine grid would visit O(distance^2) empty cells.
constexpr int kNearRings = 3;

}  // namespace

ParamLocator::ParamLocator(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv) : mesh_(mesh), uv_(uv) {
  check_inputs(mesh, uv);
  const int nf = mesh.num_faces(), nv = mesh.num_vertices();
  std::vector<std::array<Eigen::Vector2d, 2>> boxes(nf);
  for (int f = 0; f < nf; ++f) {
    const auto& face = mesh.faces[f];
    boxes[f] = {uv[face[0]].cwiseMin(uv[face[1]]).cwiseMin(uv[face[2]]),
                uv[face[0]].cwiseMax(uv[face[1]]).cwiseMax(uv[face[2]])};
  }
  faces_.build(boxes);
  vertex_face_start_.assign(nv + 1, 0);
  for (const auto& face : mesh.faces)
    for (int v : face) ++vertex_face_start_[v + 1];
  for (int v = 0; v < nv; ++v) vertex_face_start_[v + 1] += vertex_face_start_[v];
  vertex_faces_.resize(vertex_face_start_[nv]);
  std::vector<int> fill(vertex_face_start_.begin(), vertex_face_start_.end() - 1);
  for (int f = 0; f < nf; ++f)
    for (int v : mesh.faces[f]) vertex_faces_[fill[v]++] = f;
  // Boundary edges: no other face around u has both u and v (any orientation, so a badly
  // oriented neighbour does not make an interior edge look like boundary).
  std::vector<std::array<Eigen::Vector2d, 2>> edge_boxes;
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int u = mesh.faces[f][k], v = mesh.faces[f][(k + 1) % 3];
      bool shared = false;
      for (int e = vertex_face_start_[u]; e < vertex_face_start_[u + 1] && !shared; ++e) {
        const int g = vertex_faces_[e];
        shared = g != f && (mesh.faces[g][0] == v || mesh.faces[g][1] == v || mesh.faces[g][2] == v);
      }
      if (shared) continue;
      boundary_edges_.push_back({u, v, f});
      edge_boxes.push_back({uv[u].cwiseMin(uv[v]), uv[u].cwiseMax(uv[v])});
    }
  boundary_.build(edge_boxes);
}

ParamLocation ParamLocator::locate(const Eigen::Vector2d& p) const {
  if (!p.allFinite()) return {};
  const int c = faces_.index(p.y() - faces_.lo.y(), 1) * faces_.n[0] + faces_.index(p.x() - faces_.lo.x(), 0);
  ParamLocation out;
  double best = -kParamBaryTolerance;
  // Items are in ascending face order, so the strict comparison keeps the lowest id among ties.
  for (int k = faces_.start[c]; k < faces_.start[c + 1]; ++k) {
    const int f = faces_.items[k];
    const auto& face = mesh_.faces[f];
    std::array<double, 3> l{};
    if (!param_barycentric(uv_[face[0]], uv_[face[1]], uv_[face[2]], p, l)) continue;
    const double score = min3(l);
    if (score > best || (out.triangle < 0 && score >= best)) {
      best = score;
      out.triangle = f;
      out.bary = l;
    }
  }
  if (out.triangle < 0) return nearest(p);
  // Within tolerance of the triangle: clamp so the point stays on the surface patch.
  for (double& l : out.bary) l = std::max(l, 0.0);
  const double sum = out.bary[0] + out.bary[1] + out.bary[2];
  for (double& l : out.bary) l /= sum;
  out.inside = true;
  return out;
}

void ParamLocator::consider(int f, const Eigen::Vector2d& p, ParamLocation& out, double& best) const {
  const auto& face = mesh_.faces[f];
  std::array<double, 3> l;
  const double d = param_closest_on_triangle(uv_[face[0]], uv_[face[1]], uv_[face[2]], p, l);
  if (d < best || (d == best && f < out.triangle)) {
    best = d;
    out.triangle = f;
    out.bary = l;
  }
}

ParamLocation ParamLocator::nearest(const Eigen::Vector2d& p) const {
  if (!p.allFinite()) return {};
  double best = std::numeric_limits<double>::infinity();
  ParamLocation out;
  auto visit = [&](int c) {
    for (int k = faces_.start[c]; k < faces_.start[c + 1]; ++k) consider(faces_.items[k], p, out, best);
  };
  auto done = [&](int r) { return out.triangle >= 0 && std::sqrt(best) <= r * faces_.cell; };
  const int max_ring = std::max(faces_.n[0], faces_.n[1]);
  if (!ring_search(faces_, p, boundary_edges_.empty() ? max_ring : kNearRings, visit, done))
    nearest_by_boundary(p, out, best);
  out.inside = best == 0.0;
  return out;
}

void ParamLocator::nearest_by_boundary(const Eigen::Vector2d& p, ParamLocation& out, double& best) const {
  // p is farther than kNearRings cells from every triangle, so outside all of them: for an
  // embedding the closest point is on a boundary edge. Keep every edge at the least distance
  // (ties), then rank their faces, and all faces around an edge end that is the closest point,
  // exactly as the exhaustive search would.
  double edge_best = std::numeric_limits<double>::infinity();
  std::vector<std::array<int, 2>> ties;  // (edge, end: -1 interior, 0 or 1)
  auto visit = [&](int c) {
    for (int k = boundary_.start[c]; k < boundary_.start[c + 1]; ++k) {
      const int e = boundary_.items[k];
      const Eigen::Vector2d a = uv_[boundary_edges_[e][0]], d = uv_[boundary_edges_[e][1]] - a;
      const double len2 = d.squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
      const double dist2 = (a + t * d - p).squaredNorm();
      if (dist2 > edge_best) continue;
      if (dist2 < edge_best) edge_best = dist2, ties.clear();
      ties.push_back({e, t == 0.0 ? 0 : t == 1.0 ? 1 : -1});
    }
  };
  auto done = [&](int r) { return !ties.empty() && std::sqrt(edge_best) <= r * boundary_.cell; };
  ring_search(boundary_, p, std::max(boundary_.n[0], boundary_.n[1]), visit, done);
  for (const auto& [e, end] : ties) {
    consider(boundary_edges_[e][2], p, out, best);
    if (end < 0) continue;
    const int v = boundary_edges_[e][end];
    for (int k = vertex_face_start_[v]; k < vertex_face_start_[v + 1]; ++k) consider(vertex_faces_[k], p, out, best);
  }
}

Eigen::Vector3d ParamLocator::surface_point(const ParamLocation& where) const {
  if (where.triangle < 0 || where.triangle >= mesh_.num_faces())
    throw InputError("bad-location", "ParamLocator::surface_point: triangle " + std::to_string(where.triangle) +
                                         " is not a face of the mesh (" + std::to_string(mesh_.num_faces()) +
                                         " faces)");
  const auto& face = mesh_.faces[where.triangle];
  return where.bary[0] * mesh_.positions[face[0]] + where.bary[1] * mesh_.positions[face[1]] +
         where.bary[2] * mesh_.positions[face[2]];
}

}  // namespace otquad
