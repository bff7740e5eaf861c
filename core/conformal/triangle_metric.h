#pragma once
// Angles and cotangents of a triangle given only its edge lengths (the intrinsic metric), stable
// for slivers, with the convex extension of Springborn-Schroeder-Pinkall 2008 for triangles that
// break the triangle inequality: angles (pi, 0, 0) and zero cotangent weights.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

namespace otquad::conformal_detail {

struct TriangleAngles {
  std::array<double, 3> angle{};  // angle k is at the corner opposite length k (radians)
  std::array<double, 3> cot{};    // cotangent of angle k; all zero when degenerate
  bool degenerate = false;        // triangle inequality broken (or an exactly flat triangle)
};

// Lengths over the longest one: the semi-perimeter s and d[k] = s - l[k], each written as a sum of
// two lengths minus one, which is exact-ish for the longest edge. Angles are scale invariant, and
// normalising keeps Heron's product away from underflow and overflow when Newton tries large
// steps of the conformal factor. Empty when the longest length is not positive and finite.
struct HalfSums {
  double s = 0;
  std::array<double, 3> d{};
};
inline std::optional<HalfSums> half_sums(const std::array<double, 3>& lengths) {
  const double longest = std::max({lengths[0], lengths[1], lengths[2]});
  if (!(longest > 0) || !std::isfinite(longest)) return std::nullopt;
  const std::array<double, 3> l = {lengths[0] / longest, lengths[1] / longest, lengths[2] / longest};
  return HalfSums{0.5 * (l[0] + l[1] + l[2]),
                  {0.5 * (l[1] + l[2] - l[0]), 0.5 * (l[0] + l[2] - l[1]), 0.5 * (l[0] + l[1] - l[2])}};
}

// cot a = (1 - tan^2(a/2)) / (2 tan(a/2)) = (s (s-a) - (s-b)(s-c)) / (2 sqrt(s (s-a)(s-b)(s-c))), for
// a triangle whose d[k] are all positive.
inline std::array<double, 3> cotangents(const HalfSums& h) {
  const double area4 = 4.0 * std::sqrt(h.s * h.d[0] * h.d[1] * h.d[2]);  // 4 x Heron area
  std::array<double, 3> cot;
  for (int k = 0; k < 3; ++k) cot[k] = 2.0 * (h.s * h.d[k] - h.d[(k + 1) % 3] * h.d[(k + 2) % 3]) / area4;
  return cot;
}

// Lengths l[k] opposite corner k. The half-angle formula tan(a/2) = sqrt((s-b)(s-c)/(s(s-a)))
// keeps full relative precision for tiny angles, unlike acos of the law of cosines.
inline TriangleAngles triangle_angles(const std::array<double, 3>& lengths) {
  TriangleAngles t;
  const std::optional<HalfSums> h = half_sums(lengths);
  if (!h) {  // NaN angles make the caller reject the metric
    t.degenerate = true;
    t.angle.fill(std::numeric_limits<double>::quiet_NaN());
    return t;
  }
  for (int k = 0; k < 3; ++k) {
    if (h->d[k] <= 0) {
      t.degenerate = true;
      t.angle = {0, 0, 0};
      t.angle[k] = std::numbers::pi;
      return t;  // cotangents stay 0: the extended energy is linear there
    }
  }
  for (int k = 0; k < 3; ++k)
    t.angle[k] = 2.0 * std::atan(std::sqrt(h->d[(k + 1) % 3] * h->d[(k + 2) % 3] / (h->s * h->d[k])));
  t.cot = cotangents(*h);
  return t;
}

// triangle_angles(lengths).cot without the arc tangents (the same arithmetic, so the same values):
// for the cotangent weights of a fixed metric.
inline std::array<double, 3> triangle_cotangents(const std::array<double, 3>& lengths) {
  const std::optional<HalfSums> h = half_sums(lengths);
  if (!h || h->d[0] <= 0 || h->d[1] <= 0 || h->d[2] <= 0) return {0, 0, 0};
  return cotangents(*h);
}

}  // namespace otquad::conformal_detail
