#pragma once
// The analytic conformal map of a rectangle onto the unit disk. With r = K'/K = 2H/W the rectangle
// [0,W]x[0,H] is similar to [-K,K]x[0,K'], which sn(.|k) maps onto the upper half-plane (corners
// to -1, 1, 1/k, -1/k; Abramowitz-Stegun 16), and the Cayley map z -> (z - i/sqrt(k)) / (z +
// i/sqrt(k)) then onto the disk, the rectangle's centre (sn(iK'/2) = i/sqrt(k)) going to 0. Written
// with Jacobi theta functions of the nome q = exp(-pi r) (sn = theta3(0)/theta2(0) *
// theta1(v)/theta4(v), v = pi u / (2K)), the constants cancel:
//   w = (theta1(v) - i theta4(v)) / (theta1(v) + i theta4(v)),  v = pi (x - W/2 + i y) / W,
// so neither k nor K is needed, and the pole of sn (the top side's midpoint) is an ordinary point.
// A rectangle wider than tall is first turned by 90 degrees, so q <= exp(-2 pi) and four terms of
// each theta series are exact to double precision.
#include <Eigen/Core>

namespace otquad {

class RectangleToDisk {
 public:
  // Throws InputError("invalid-rectangle") unless both sides are positive and finite.
  RectangleToDisk(double width, double height);

  // Image of a point of the closed rectangle [0,W]x[0,H]: in the closed unit disk, on the circle
  // (to rounding) for points on the rectangle's sides, counter-clockwise along them.
  Eigen::Vector2d operator()(const Eigen::Vector2d& p) const;

 private:
  bool turned_;   // the rectangle is wider than tall: map (x, y) -> (H - y, x) first
  double width_;  // of the (turned) rectangle
  double log_q_;  // log of the nome, -2 pi height / width of the (turned) rectangle
};

}  // namespace otquad
