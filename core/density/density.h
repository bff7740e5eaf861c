#pragma once
// The user's density wish rho on the surface, and the OT target masses it implies.
//   rho(x) = (base + sum_k a_k exp(-|x - c_k|^2 / (2 s_k^2))) * vertex_scale(x)
// Euclidean distance in mesh units. Promise: surface area of a quad is proportional to 1/rho.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/mesh/tri_mesh.h"

namespace otquad {

struct GaussianBump {
  std::optional<Eigen::Vector3d> center;  // exactly one of center / vertex is set
  std::optional<int> vertex;              // input vertex id whose position is the centre
  double sigma = 1.0;                     // mesh units, > 0
  double amplitude = 0.0;                 // may be negative while rho stays positive
};

struct DensityField {
  double base = 1.0;
  std::vector<GaussianBump> bumps;
  std::vector<double> vertex_scale;  // empty, or one factor > 0 per input vertex
};

// A rule the field breaks, located by the JSON pointer of the spec member at fault.
struct FieldError {
  std::string pointer;  // e.g. "/density/bumps/1/vertex"
  std::string message;
};

// The rules that need no mesh: finite numbers, sigma > 0, one of center/vertex per bump,
// vertex_scale values > 0.
std::vector<FieldError> check_density_values(const DensityField& field);

// check_density_values, then the field against a mesh of `num_input_vertices` input vertices (ids as in the file)
// whose positions are `positions`: vertex ids in range, vertex_scale length, and rho > 0 at
// every vertex (naming the first vertex where it is not).
std::vector<FieldError> check_density_field(const DensityField& field,
                                            const std::vector<Eigen::Vector3d>& positions);

// rho at each of `positions` (input numbering: vertex_scale[i] applies to positions[i]).
std::vector<double> evaluate_density(const DensityField& field,
                                     const std::vector<Eigen::Vector3d>& positions);

// nu_i proportional to rho_i * area_i, scaled so the masses sum to `total` exactly.
std::vector<double> target_masses(const std::vector<double>& rho, const std::vector<double>& area,
                                  double total);

}  // namespace otquad
