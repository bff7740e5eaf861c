#pragma once
// Source domain of the semi-discrete OT: a convex polygon in the parameter plane, with the
// axis-aligned box (the rectangle layout) as the default case and a regular N-gon standing in
// for the unit disk (the O-grid layout).
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/common/box2.h"

namespace otquad {

// Why a vertex list is not a convex polygon: `vertex` is the offending vertex (-1: the list as a
// whole), `message` says what is wrong with it.
struct PolygonDefect {
  int vertex = -1;
  std::string message;
};

// Requirements of ConvexDomain::polygon: at least 3 finite vertices, counter-clockwise, every
// turn strictly left (no repeated or collinear vertices), winding once around its interior.
std::optional<PolygonDefect> convex_polygon_defect(const std::vector<Eigen::Vector2d>& vertices);

class ConvexDomain {
 public:
  ConvexDomain() = default;  // the empty box at the origin
  // Implicit: a box is the common case and most callers have a Box2.
  ConvexDomain(const Box2& box);  // NOLINT(google-explicit-constructor)
  // `vertices` counter-clockwise; they must pass convex_polygon_defect (not checked here: the
  // OT solver validates its problem and throws InputError).
  static ConvexDomain polygon(std::vector<Eigen::Vector2d> vertices);

  // True for a domain built from a Box2 (a 4-vertex polygon given as such is not a box).
  bool is_box() const { return is_box_; }
  // The box itself, or the polygon's bounding box.
  const Box2& bounds() const { return bounds_; }
  // Counter-clockwise; empty for a box (use bounds()).
  const std::vector<Eigen::Vector2d>& polygon_vertices() const { return vertices_; }
  double area() const { return area_; }
  // Closed: points on the boundary are inside (for a polygon, up to 1e-12 times the bounding
  // box's diagonal, so that a vertex or a point on an edge is not refused over rounding).
  // O(log N) for an N-gon.
  bool contains(const Eigen::Vector2d& p) const;

  // For clipping against the polygon (meaningless for a box): a point strictly inside, the
  // radius of a disk about it inside the polygon (shrunk by a relative 1e-9 so that rounding
  // cannot put a point of the disk outside), and the polar angle about it of every vertex,
  // increasing and unwrapped: angles()[k] in [angles()[0], angles()[0] + 2 pi).
  const Eigen::Vector2d& interior_point() const { return interior_; }
  double inner_radius() const { return inner_radius_; }
  const std::vector<double>& angles() const { return angles_; }
  // The edges whose angular ranges about interior_point() meet [start, start + span] (radians,
  // span in [0, 2 pi)): `count` consecutive edges from `first`, wrapping around; edge k runs
  // from vertex k to k + 1. O(log N).
  struct EdgeRange {
    int first = 0, count = 0;
  };
  EdgeRange edges_in_angles(double start, double span) const;

 private:
  bool is_box_ = true;
  Box2 bounds_;
  std::vector<Eigen::Vector2d> vertices_;
  double area_ = 0;
  Eigen::Vector2d interior_ = Eigen::Vector2d::Zero();
  double inner_radius_ = 0;
  std::vector<double> angles_;
};

// Regular `sides`-gon circumscribed about the disk (center, radius): the disk's every point is
// inside, the edges touch the circle at their midpoints, and the area exceeds the disk's by a
// relative (pi/N)^2 / 3 + O(N^-4) (3.1e-6 at N = 1024). Vertex 0 at angle pi / N.
ConvexDomain make_disk_domain(const Eigen::Vector2d& center, double radius, int sides);

}  // namespace otquad
