#pragma once
// How well a parameterisation and a quad mesh keep the density promise.
#include <array>
#include <vector>

#include <Eigen/Core>

#include "core/common/stats.h"
#include "core/mesh/tri_mesh.h"
#include "core/pipeline/pipeline.h"
#include "core/quad/quad_mesh.h"

namespace otquad {

// The paper's Figure 9 measure per triangle t:
//   r_t = log( (|t_2D| / sum |t_2D|) / (rho_t |t_3D| / sum rho_t |t_3D|) ),  rho_t = mean of corners.
// 0 everywhere means every triangle got exactly its share of the domain. Degenerate images are
// skipped (counted in the summary's count only when finite).
Summary area_log_ratio(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv,
                       const std::vector<double>& rho);

// rho at each quad node, interpolated in the node's triangle from its parameter position.
std::vector<double> rho_at_nodes(const QuadMesh& quads, const TriMesh& mesh,
                                 const std::vector<Eigen::Vector2d>& uv,
                                 const std::vector<double>& rho);

// Area of quad q (node ids) as two triangles split along the diagonal from its first node to its third: what the density promise
// measures and the equidistribution evens out.
double quad_surface_area(const QuadMesh& quads, const std::array<int, 4>& q);

// Least-squares line log(quad surface area) = slope * log(rho at the quad) + intercept.
// The promise is slope -1, R^2 1. For (nearly) uniform rho the slope is undefined: slope and
// R^2 are then 0 and `quads` still counts the sample.
DensityFidelity density_fidelity(const QuadMesh& quads, const std::vector<double>& node_rho);

}  // namespace otquad
