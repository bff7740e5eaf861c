#include "core/conformal/distortion.h"

#include <cmath>
#include <limits>

#include <Eigen/Dense>

namespace otquad::conformal_detail {

double triangle_area_2d(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}

double quasi_conformal_ratio(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                             const Eigen::Vector2d& q0, const Eigen::Vector2d& q1, const Eigen::Vector2d& q2) {
  const Eigen::Vector3d e1 = p1 - p0, e2 = p2 - p0;
  const double l1 = e1.norm();
  const double x2 = e1.dot(e2) / l1, y2 = e1.cross(e2).norm() / l1;
  Eigen::Matrix2d source, image;
  source << l1, x2, 0, y2;
  image << (q1 - q0).x(), (q2 - q0).x(), (q1 - q0).y(), (q2 - q0).y();
  const Eigen::Matrix2d j = image * source.inverse();
  // J = conformal part + anti-conformal part, with |J|'s singular values Q + R and |Q - R|; this
  // stays accurate near 1, where (r + sqrt(r^2 - 4)) / 2 of r = |J|_F^2 / det loses half the digits.
  const double q = 0.5 * std::hypot(j(0, 0) + j(1, 1), j(1, 0) - j(0, 1));
  const double r = 0.5 * std::hypot(j(0, 0) - j(1, 1), j(1, 0) + j(0, 1));
  if (!(q > r)) return std::numeric_limits<double>::infinity();
  return (q + r) / (q - r);
}

}  // namespace otquad::conformal_detail
