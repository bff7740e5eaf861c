#pragma once
// Angles and cotangents of a triangle given only its edge lengths (the intrinsic metric), stable
// for slivers, with the convex extension of Springborn-Schroeder-Pinkall 2008 for triangles that
// break the triangle inequality: angles (pi, 0, 0) and zero cotangent weights.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

namespace otquad::conformal_detail {

struct TriangleAngles {
  std::array<double, 3> angle{};  // angle k is at the corner opposite length k (radians)
  std::array<double, 3> cot{};    // cotangent of angle k; all zero when degenerate
  bool degenerate = false;        // triangle inequality broken (or an exactly flat triangle)
};

// Lengths l[k] opposite corner k. The half-angle formula tan(a/2) = sqrt((s-b)(s-c)/(s(s-a)))
// keeps full relative precision for tiny angles, unlike acos of the law of cosines.
inline TriangleAngles triangle_angles(const std::array<double, 3>& lengths) {
  TriangleAngles t;
  // Angles are scale invariant: normalising by the longest edge keeps Heron's product away from
  // underflow and overflow when Newton tries large steps of the conformal factor.
  const double longest = std::max({lengths[0], lengths[1], lengths[2]});
  if (!(longest > 0) || !std::isfinite(longest)) {  // NaN angles make the caller reject the metric
    t.degenerate = true;
    t.angle.fill(std::numeric_limits<double>::quiet_NaN());
    return t;
  }
  const std::array<double, 3> l = {lengths[0] / longest, lengths[1] / longest, lengths[2] / longest};
  const double s = 0.5 * (l[0] + l[1] + l[2]);
  // (s - l_k) as a sum of two lengths minus one, which is exact-ish for the longest edge.
  const std::array<double, 3> d = {0.5 * (l[1] + l[2] - l[0]), 0.5 * (l[0] + l[2] - l[1]),
                                   0.5 * (l[0] + l[1] - l[2])};
  for (int k = 0; k < 3; ++k) {
    if (d[k] <= 0) {
      t.degenerate = true;
      t.angle = {0, 0, 0};
      t.angle[k] = std::numbers::pi;
      return t;  // cotangents stay 0: the extended energy is linear there
    }
  }
  const double area4 = 4.0 * std::sqrt(s * d[0] * d[1] * d[2]);  // 4 x Heron area
  for (int k = 0; k < 3; ++k) {
    const int i = (k + 1) % 3, j = (k + 2) % 3;
    const double num = d[i] * d[j], den = s * d[k];
    t.angle[k] = 2.0 * std::atan(std::sqrt(num / den));
    // cot a = (1 - tan^2(a/2)) / (2 tan(a/2)) = (s (s-a) - (s-b)(s-c)) / (2 sqrt(s (s-a)(s-b)(s-c)))
    t.cot[k] = 2.0 * (den - num) / area4;
  }
  return t;
}

// triangle_angles(lengths).cot without the arc tangents (the same arithmetic, so the same values):
// for the cotangent weights of a fixed metric.
inline std::array<double, 3> triangle_cotangents(const std::array<double, 3>& lengths) {
  const double longest = std::max({lengths[0], lengths[1], lengths[2]});
  if (!(longest > 0) || !std::isfinite(longest)) return {0, 0, 0};
  const std::array<double, 3> l = {lengths[0] / longest, lengths[1] / longest, lengths[2] / longest};
  const double s = 0.5 * (l[0] + l[1] + l[2]);
  const std::array<double, 3> d = {0.5 * (l[1] + l[2] - l[0]), 0.5 * (l[0] + l[2] - l[1]),
                                   0.5 * (l[0] + l[1] - l[2])};
  if (d[0] <= 0 || d[1] <= 0 || d[2] <= 0) return {0, 0, 0};
  const double area4 = 4.0 * std::sqrt(s * d[0] * d[1] * d[2]);
  std::array<double, 3> cot;
  for (int k = 0; k < 3; ++k) {
    const int i = (k + 1) % 3, j = (k + 2) % 3;
    cot[k] = 2.0 * (s * d[k] - d[i] * d[j]) / area4;
  }
  return cot;
}

}  // namespace otquad::conformal_detail
