#pragma once
#include <Eigen/Core>

namespace otquad {

// Axis-aligned rectangle [lo.x, hi.x] x [lo.y, hi.y] in the parameter plane.
struct Box2 {
  Eigen::Vector2d lo = Eigen::Vector2d::Zero();
  Eigen::Vector2d hi = Eigen::Vector2d::Zero();

  double width() const { return hi.x() - lo.x(); }
  double height() const { return hi.y() - lo.y(); }
  double area() const { return width() * height(); }
  Eigen::Vector2d center() const { return 0.5 * (lo + hi); }
  // The box scaled by `factor` about its centre.
  Box2 scaled(double factor) const {
    const Eigen::Vector2d c = center(), half = 0.5 * factor * (hi - lo);
    return {c - half, c + half};
  }
  // Corner k, counter-clockwise from lo: 0 = lo, 1 = (hi.x, lo.y), 2 = hi, 3 = (lo.x, hi.y).
  Eigen::Vector2d corner(int k) const {
    switch (k & 3) {
      case 0: return lo;
      case 1: return {hi.x(), lo.y()};
      case 2: return hi;
      default: return {lo.x(), hi.y()};
    }
  }
};

}  // namespace otquad
