// Point location by a uniform bucket grid. A triangle is listed in every cell its bounding box
// meets, so a point's own cell lists every triangle that can hold it: containment is one cell
// scan. The nearest-triangle fallback searches square rings of cells around the point's cell until
// no unvisited cell can hold anything closer. Walking from a neighbour would be cheaper per query
// but is not robust on folded or degenerate parameterisations; the grid is.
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

ParamLocator::ParamLocator(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv) : mesh_(mesh), uv_(uv) {
  check_inputs(mesh, uv);
  const auto& faces = mesh.faces;
  lo_ = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo_;
  for (const auto& f : faces)
    for (int k : f) {
      lo_ = lo_.cwiseMin(uv[k]);
      hi = hi.cwiseMax(uv[k]);
    }
  const Eigen::Vector2d size = (hi - lo_).cwiseMax(1e-300);
  const double side = std::max(std::sqrt(faces.size() + 1.0), 1.0);
  cell_ = std::max(size.x(), size.y()) / side;
  if (!(cell_ > 0)) cell_ = 1;
  n_[0] = std::clamp(static_cast<int>(size.x() / cell_) + 1, 1, 1 << 14);
  n_[1] = std::clamp(static_cast<int>(size.y() / cell_) + 1, 1, 1 << 14);
  std::vector<int> count(static_cast<size_t>(n_[0]) * n_[1] + 1, 0);
  auto each_cell = [&](int f, auto&& visit) {
    Eigen::Vector2d flo = uv[faces[f][0]], fhi = flo;
    for (int k : faces[f]) {
      flo = flo.cwiseMin(uv[k]);
      fhi = fhi.cwiseMax(uv[k]);
    }
    const int i0 = cell_index(flo.x() - lo_.x(), 0), i1 = cell_index(fhi.x() - lo_.x(), 0);
    const int j0 = cell_index(flo.y() - lo_.y(), 1), j1 = cell_index(fhi.y() - lo_.y(), 1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) visit(j * n_[0] + i);
  };
  for (int f = 0; f < static_cast<int>(faces.size()); ++f) each_cell(f, [&](int c) { ++count[c + 1]; });
  for (size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
  start_ = count;
  items_.resize(count.back());
  for (int f = 0; f < static_cast<int>(faces.size()); ++f) each_cell(f, [&](int c) { items_[count[c]++] = f; });
}

int ParamLocator::cell_index(double offset, int axis) const {
  // Clamping in double before the cast: a far-away query must not overflow int.
  const double c = std::clamp(std::floor(offset / cell_), 0.0, double(n_[axis] - 1));
  return static_cast<int>(c);
}

ParamLocation ParamLocator::locate(const Eigen::Vector2d& p) const {
  if (!p.allFinite()) return {};
  const int c = cell_index(p.y() - lo_.y(), 1) * n_[0] + cell_index(p.x() - lo_.x(), 0);
  ParamLocation out;
  double best = -kParamBaryTolerance;
  // Items are in ascending face order, so the strict comparison keeps the lowest id among ties.
  for (int k = start_[c]; k < start_[c + 1]; ++k) {
    const int f = items_[k];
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

ParamLocation ParamLocator::nearest(const Eigen::Vector2d& p) const {
  if (!p.allFinite()) return {};
  const int ci = cell_index(p.x() - lo_.x(), 0), cj = cell_index(p.y() - lo_.y(), 1);
  double best = std::numeric_limits<double>::infinity();
  ParamLocation out;
  const int max_ring = std::max(n_[0], n_[1]);
  for (int r = 0; r <= max_ring; ++r) {
    for (int j = cj - r; j <= cj + r; ++j) {
      if (j < 0 || j >= n_[1]) continue;
      const bool edge_row = (j == cj - r || j == cj + r);
      for (int i = ci - r; i <= ci + r; i += (edge_row ? 1 : 2 * std::max(r, 1))) {
        if (i < 0 || i >= n_[0]) continue;
        const int c = j * n_[0] + i;
        for (int k = start_[c]; k < start_[c + 1]; ++k) {
          const int f = items_[k];
          const auto& face = mesh_.faces[f];
          std::array<double, 3> l;
          const double d = param_closest_on_triangle(uv_[face[0]], uv_[face[1]], uv_[face[2]], p, l);
          if (d < best || (d == best && f < out.triangle)) {
            best = d;
            out.triangle = f;
            out.bary = l;
          }
        }
      }
    }
    // Every cell outside ring r is at least r cells away from p's cell (also for p outside the
    // grid, whose cell index is clamped).
    if (out.triangle >= 0 && std::sqrt(best) <= r * cell_) break;
  }
  out.inside = best == 0.0;
  return out;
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
