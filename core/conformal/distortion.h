#pragma once
// Distortion measures of a planar image of a triangle mesh, shared by the rectangle and disk maps.
#include <vector>

#include <Eigen/Core>

#include "core/common/stats.h"
#include "core/mesh/tri_mesh.h"

namespace otquad::conformal_detail {

// Signed area of the planar triangle (a, b, c): positive when counter-clockwise.
double triangle_area_2d(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c);

// Ratio of singular values of the affine map from the 3D triangle (p0, p1, p2) to its image
// (q0, q1, q2): >= 1, 1 for a similarity; infinity for a flat or orientation-reversing image.
double quasi_conformal_ratio(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                             const Eigen::Vector2d& q0, const Eigen::Vector2d& q1, const Eigen::Vector2d& q2);

struct MapDistortion {
  Summary quasi_conformal;  // per triangle, quasi_conformal_ratio
  Summary log_area_ratio;   // per triangle, log(param area / surface area), both normalised to sum 1
};
MapDistortion measure_distortion(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv);

// Spread (max - min) of the log scale factors u = log(param / surface vertex area) / 2 of a planar
// map, from vertex area ratios (for maps without a metric u of their own).
double area_scale_spread(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv);

}  // namespace otquad::conformal_detail
