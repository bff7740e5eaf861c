#pragma once
// Distortion measures of a planar image of a triangle mesh, shared by the rectangle and disk maps.
#include <Eigen/Core>

namespace otquad::conformal_detail {

// Signed area of the planar triangle (a, b, c): positive when counter-clockwise.
double triangle_area_2d(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c);

// Ratio of singular values of the affine map from the 3D triangle (p0, p1, p2) to its image
// (q0, q1, q2): >= 1, 1 for a similarity; infinity for a flat or orientation-reversing image.
double quasi_conformal_ratio(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                             const Eigen::Vector2d& q0, const Eigen::Vector2d& q1, const Eigen::Vector2d& q2);

}  // namespace otquad::conformal_detail
