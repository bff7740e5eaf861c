#include "core/density/density.h"

#include <cmath>
#include <limits>
#include <sstream>

namespace otquad {
namespace {

std::string bump_pointer(size_t k, const char* member) {
  return "/density/bumps/" + std::to_string(k) + "/" + member;
}

// rho at one point before vertex_scale; bump centres resolved against `positions`.
double unscaled_density(const DensityField& field, const std::vector<Eigen::Vector3d>& positions,
                        const Eigen::Vector3d& x) {
  double rho = field.base;
  for (const auto& bump : field.bumps) {
    const Eigen::Vector3d c = bump.center ? *bump.center : positions[*bump.vertex];
    rho += bump.amplitude * std::exp(-(x - c).squaredNorm() / (2.0 * bump.sigma * bump.sigma));
  }
  return rho;
}

}  // namespace

std::vector<FieldError> check_density_values(const DensityField& field) {
  std::vector<FieldError> errors;
  if (!std::isfinite(field.base)) errors.push_back({"/density/base", "must be a finite number"});
  for (size_t k = 0; k < field.bumps.size(); ++k) {
    const auto& b = field.bumps[k];
    if (b.center.has_value() == b.vertex.has_value())
      errors.push_back({"/density/bumps/" + std::to_string(k), "needs exactly one of \"center\" and \"vertex\""});
    if (b.center && !b.center->allFinite()) errors.push_back({bump_pointer(k, "center"), "must be three finite numbers"});
    if (!(b.sigma > 0) || !std::isfinite(b.sigma)) errors.push_back({bump_pointer(k, "sigma"), "must be a finite number > 0"});
    if (!std::isfinite(b.amplitude)) errors.push_back({bump_pointer(k, "amplitude"), "must be a finite number"});
  }
  for (size_t i = 0; i < field.vertex_scale.size(); ++i)
    if (!(field.vertex_scale[i] > 0) || !std::isfinite(field.vertex_scale[i])) {
      errors.push_back({"/density/vertex_scale/" + std::to_string(i), "must be a finite number > 0"});
      break;  // one pointer is enough: the rest of a bad array is usually bad the same way
    }
  return errors;
}

std::vector<FieldError> check_density_field(const DensityField& field,
                                            const std::vector<Eigen::Vector3d>& positions) {
  std::vector<FieldError> errors = check_density_values(field);
  const int n = static_cast<int>(positions.size());
  for (size_t k = 0; k < field.bumps.size(); ++k) {
    const auto& v = field.bumps[k].vertex;
    if (v && (*v < 0 || *v >= n))
      errors.push_back({bump_pointer(k, "vertex"), "vertex id " + std::to_string(*v) +
                                                       " is out of range (the mesh has " + std::to_string(n) +
                                                       " vertices, ids 0.." + std::to_string(n - 1) + ")"});
  }
  if (!field.vertex_scale.empty() && static_cast<int>(field.vertex_scale.size()) != n)
    errors.push_back({"/density/vertex_scale", "has " + std::to_string(field.vertex_scale.size()) +
                                                   " values but the mesh has " + std::to_string(n) + " vertices"});
  if (!errors.empty()) return errors;  // rho is only meaningful for a well-formed field

  int bad_vertex = -1, bad_count = 0;
  double bad_value = 0;
  for (int i = 0; i < n; ++i) {
    const double rho = unscaled_density(field, positions, positions[i]);
    if (!(rho > 0) || !std::isfinite(rho)) {
      if (bad_vertex < 0) bad_vertex = i, bad_value = rho;
      ++bad_count;
    }
  }
  if (bad_vertex >= 0) {
    std::ostringstream msg;
    msg << "rho must be positive at every vertex, but it is " << bad_value << " at vertex " << bad_vertex;
    if (bad_count > 1) msg << " (and " << bad_count - 1 << " more vertices)";
    msg << "; raise base or reduce the negative amplitudes";
    errors.push_back({"/density", msg.str()});
  }
  return errors;
}

std::vector<double> evaluate_density(const DensityField& field,
                                     const std::vector<Eigen::Vector3d>& positions) {
  std::vector<double> rho(positions.size());
  for (size_t i = 0; i < positions.size(); ++i) {
    rho[i] = unscaled_density(field, positions, positions[i]);
    if (!field.vertex_scale.empty()) rho[i] *= field.vertex_scale[i];
  }
  return rho;
}

std::vector<double> target_masses(const std::vector<double>& rho, const std::vector<double>& area,
                                  double total) {
  std::vector<double> nu(rho.size());
  double sum = 0;
  for (size_t i = 0; i < rho.size(); ++i) sum += (nu[i] = rho[i] * area[i]);
  for (double& m : nu) m *= total / sum;
  return nu;
}

}  // namespace otquad
