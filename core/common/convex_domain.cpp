#include "core/common/convex_domain.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace otquad {
namespace {

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

}  // namespace

std::optional<PolygonDefect> convex_polygon_defect(const std::vector<Eigen::Vector2d>& vertices) {
  const int n = static_cast<int>(vertices.size());
  if (n < 3) return PolygonDefect{-1, "a polygon needs at least 3 vertices, got " + std::to_string(n)};
  for (int k = 0; k < n; ++k)
    if (!vertices[k].allFinite()) return PolygonDefect{k, "vertex " + std::to_string(k) + " is not finite"};
  double turning = 0;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d in = vertices[k] - vertices[(k + n - 1) % n];
    const Eigen::Vector2d out = vertices[(k + 1) % n] - vertices[k];
    const double c = cross(in, out);
    // Relative threshold: a turn at the rounding level of the coordinates is a collinear vertex.
    if (!(c > 1e-14 * in.norm() * out.norm()))
      return PolygonDefect{k, "vertex " + std::to_string(k) +
                                  " does not turn left (the polygon must be convex and counter-clockwise, "
                                  "without repeated or collinear vertices)"};
    turning += std::atan2(c, in.dot(out));
  }
  // Every turn is left, so only the total tells a simple polygon (2 pi) from a star that winds
  // around more than once.
  if (turning > 2 * std::numbers::pi + 1e-6)
    return PolygonDefect{-1, "the polygon winds " + std::to_string(turning / (2 * std::numbers::pi)) +
                                 " times around its interior (self-intersecting)"};
  return std::nullopt;
}

ConvexDomain::ConvexDomain(const Box2& box) : bounds_(box), area_(box.area()) {}

ConvexDomain ConvexDomain::polygon(std::vector<Eigen::Vector2d> vertices) {
  ConvexDomain d;
  d.is_box_ = false;
  d.vertices_ = std::move(vertices);
  const int n = static_cast<int>(d.vertices_.size());
  if (n == 0) return d;
  d.bounds_ = {d.vertices_[0], d.vertices_[0]};
  for (const auto& v : d.vertices_) {
    d.bounds_.lo = d.bounds_.lo.cwiseMin(v);
    d.bounds_.hi = d.bounds_.hi.cwiseMax(v);
  }
  // Shoelace about vertex 0: coordinates relative to the polygon keep the digits of a small
  // polygon far from the origin.
  const Eigen::Vector2d origin = d.vertices_[0];
  double twice_area = 0;
  Eigen::Vector2d moment = Eigen::Vector2d::Zero();
  for (int k = 1; k + 1 < n; ++k) {
    const Eigen::Vector2d p = d.vertices_[k] - origin, q = d.vertices_[k + 1] - origin;
    const double c = cross(p, q);
    twice_area += c;
    moment += c * (p + q);
  }
  d.area_ = 0.5 * twice_area;
  if (!(twice_area > 0)) return d;  // not a polygon: validation refuses it before any use
  d.interior_ = origin + moment / (3.0 * twice_area);
  double radius = HUGE_VAL;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d edge = d.vertices_[(k + 1) % n] - d.vertices_[k];
    radius = std::min(radius, cross(edge, d.interior_ - d.vertices_[k]) / edge.norm());
  }
  d.inner_radius_ = std::max(0.0, radius * (1 - 1e-9));
  d.angles_.resize(n);
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d u = d.vertices_[k] - d.interior_;
    double a = std::atan2(u.y(), u.x());
    if (k > 0)
      while (a < d.angles_[k - 1]) a += 2 * std::numbers::pi;
    d.angles_[k] = a;
  }
  return d;
}

ConvexDomain::EdgeRange ConvexDomain::edges_in_angles(double start, double span) const {
  const int n = static_cast<int>(angles_.size());
  if (n == 0) return {};
  const double first_angle = angles_.front(), turn = 2 * std::numbers::pi;
  double a = first_angle + std::fmod(start - first_angle, turn);
  if (a < first_angle) a += turn;
  if (a >= first_angle + turn) a -= turn;
  const int first =
      std::clamp(static_cast<int>(std::upper_bound(angles_.begin(), angles_.end(), a) - angles_.begin()) - 1, 0, n - 1);
  // Edge j (counted on past n) starts at angles_[j mod n] + 2 pi * (j div n).
  const double end = a + span;
  int count = 1;
  while (count < n) {
    const int j = first + count;
    if (angles_[j % n] + turn * (j / n) >= end) break;
    ++count;
  }
  return {first, count};
}

bool ConvexDomain::contains(const Eigen::Vector2d& p) const {
  if (is_box_) return p.x() >= bounds_.lo.x() && p.x() <= bounds_.hi.x() && p.y() >= bounds_.lo.y() && p.y() <= bounds_.hi.y();
  if (angles_.empty()) return false;
  const Eigen::Vector2d d = p - interior_;
  if (d.squaredNorm() <= inner_radius_ * inner_radius_) return true;
  // p lies in the angular wedge of edge k; its neighbours too in case rounding put the angle
  // across a vertex. Being inside all three half-planes is then equivalent to being inside.
  const int n = static_cast<int>(vertices_.size());
  const int k = edges_in_angles(std::atan2(d.y(), d.x()), 0).first;
  const double slack = 1e-12 * (bounds_.hi - bounds_.lo).norm();
  for (int e : {k + n - 1, k, k + 1}) {
    const Eigen::Vector2d& a = vertices_[e % n];
    const Eigen::Vector2d edge = vertices_[(e + 1) % n] - a;
    if (cross(edge, p - a) < -slack * edge.norm()) return false;
  }
  return true;
}

ConvexDomain make_disk_domain(const Eigen::Vector2d& center, double radius, int sides) {
  std::vector<Eigen::Vector2d> vertices(std::max(sides, 0));
  const double step = 2 * std::numbers::pi / sides, corner = radius / std::cos(0.5 * step);
  for (int k = 0; k < sides; ++k) {
    const double a = (k + 0.5) * step;
    vertices[k] = center + corner * Eigen::Vector2d(std::cos(a), std::sin(a));
  }
  return ConvexDomain::polygon(std::move(vertices));
}

}  // namespace otquad
