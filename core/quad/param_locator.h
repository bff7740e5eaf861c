#pragma once
// Point location in a 2D parameterisation of a triangle mesh: which triangle holds a parameter
// point, with what barycentrics, and where that is on the surface. Used by every pull-back of a
// parameter-domain layout (rectangle grid, O-grid, smoothing that moves nodes in uv).
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "core/mesh/tri_mesh.h"

namespace otquad {

struct ParamLocation {
  int triangle = -1;            // face id of the mesh, -1 when nothing was located
  std::array<double, 3> bary{};  // barycentrics of face[0..2], >= 0, summing to 1
  bool inside = false;          // the point lies in `triangle` (up to kParamBaryTolerance)
};

// Barycentrics tolerated below zero when deciding containment: points on a shared edge or vertex
// must be found by at least one triangle despite rounding. Barycentrics are scale-free.
inline constexpr double kParamBaryTolerance = 1e-12;

// Barycentrics of p in triangle (a, b, c), in coordinates local to `a` for precision; either
// orientation. False (and `out` untouched) for a degenerate triangle.
// Inline: the rectangle pull-back's rasteriser calls it once per (triangle, node) pair.
inline bool param_barycentric(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                              const Eigen::Vector2d& p, std::array<double, 3>& out) {
  const Eigen::Vector2d ab = b - a, ac = c - a, ap = p - a;
  const double area = ab.x() * ac.y() - ab.y() * ac.x();
  const double scale = ab.squaredNorm() + ac.squaredNorm();
  if (!(std::abs(area) > 1e-14 * scale)) return false;
  const double l1 = (ap.x() * ac.y() - ap.y() * ac.x()) / area, l2 = (ab.x() * ap.y() - ab.y() * ap.x()) / area;
  out = {1.0 - l1 - l2, l1, l2};
  return true;
}

// The point of triangle (a, b, c) closest to p, as clamped barycentrics; returns the squared
// distance (0 inside). Works for degenerate triangles (edge projections only).
double param_closest_on_triangle(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                                 const Eigen::Vector2d& p, std::array<double, 3>& out);

// A uniform bucket grid over the triangles' uv bounding boxes (about one cell per triangle), built
// once; queries are const and thread-safe. The mesh and uv are referenced, not copied: they must
// outlive the locator (temporaries are refused at compile time).
// Throws InputError: "uv-size", "uv-not-finite", "empty-mesh", "bad-face-index".
class ParamLocator {
 public:
  ParamLocator(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv);
  ParamLocator(const TriMesh&&, const std::vector<Eigen::Vector2d>&) = delete;
  ParamLocator(const TriMesh&, const std::vector<Eigen::Vector2d>&&) = delete;

  // The triangle holding p most deeply (largest minimum barycentric; ties: lowest triangle id),
  // barycentrics clamped to the triangle; if none holds p (outside the parameter domain, or a
  // gap), the nearest triangle (ties: lowest id) with the barycentrics of the closest point and
  // inside = false. Deterministic; never fails for finite p (non-finite p: triangle = -1).
  ParamLocation locate(const Eigen::Vector2d& p) const;

  // Only the nearest-triangle search (distance 0 inside; no depth ranking), for callers that
  // already know no triangle holds p.
  ParamLocation nearest(const Eigen::Vector2d& p) const;

  // The barycentric interpolation of the triangle's 3D positions. Throws InputError
  // ("bad-location") for a triangle id outside the mesh.
  Eigen::Vector3d surface_point(const ParamLocation& where) const;

  const TriMesh& mesh() const { return mesh_; }
  const std::vector<Eigen::Vector2d>& uv() const { return uv_; }

 private:
  int cell_index(double offset, int axis) const;

  const TriMesh& mesh_;
  const std::vector<Eigen::Vector2d>& uv_;
  Eigen::Vector2d lo_;
  double cell_ = 1;
  int n_[2] = {1, 1};
  std::vector<int> start_, items_;  // items_[start_[c] .. start_[c + 1]): faces whose box meets cell c, ascending
};

}  // namespace otquad
