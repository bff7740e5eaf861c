#include "core/pipeline/fidelity.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace otquad {
namespace {

double area2d(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}
double area3d(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  return 0.5 * (b - a).cross(c - a).norm();
}

}  // namespace

Summary area_log_ratio(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv,
                       const std::vector<double>& rho) {
  const int m = mesh.num_faces();
  std::vector<double> a2(m), w3(m);
  double sum2 = 0, sum3 = 0;
  for (int f = 0; f < m; ++f) {
    const auto& t = mesh.faces[f];
    a2[f] = area2d(uv[t[0]], uv[t[1]], uv[t[2]]);
    const double rho_t = (rho[t[0]] + rho[t[1]] + rho[t[2]]) / 3.0;
    w3[f] = rho_t * area3d(mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]);
    sum2 += a2[f];
    sum3 += w3[f];
  }
  std::vector<double> r;
  r.reserve(m);
  for (int f = 0; f < m; ++f) {
    if (!(a2[f] > 0) || !(w3[f] > 0)) continue;
    r.push_back(std::log((a2[f] / sum2) / (w3[f] / sum3)));
  }
  return summarize(std::move(r));
}

std::vector<double> rho_at_nodes(const QuadMesh& quads, const TriMesh& mesh,
                                 const std::vector<Eigen::Vector2d>& uv,
                                 const std::vector<double>& rho) {
  std::vector<double> out(quads.nodes.size());
  for (size_t i = 0; i < quads.nodes.size(); ++i) {
    const auto& t = mesh.faces[quads.node_triangle[i]];
    const Eigen::Vector2d& p = quads.params[i];
    const double total = area2d(uv[t[0]], uv[t[1]], uv[t[2]]);
    double b0 = area2d(p, uv[t[1]], uv[t[2]]) / total, b1 = area2d(uv[t[0]], p, uv[t[2]]) / total;
    b0 = std::clamp(b0, 0.0, 1.0);
    b1 = std::clamp(b1, 0.0, 1.0 - b0);
    out[i] = b0 * rho[t[0]] + b1 * rho[t[1]] + (1.0 - b0 - b1) * rho[t[2]];
  }
  return out;
}

double quad_surface_area(const QuadMesh& quads, const std::array<int, 4>& q) {
  const auto &a = quads.nodes[q[0]], &b = quads.nodes[q[1]], &c = quads.nodes[q[2]], &d = quads.nodes[q[3]];
  return area3d(a, b, c) + area3d(a, c, d);
}

DensityFidelity density_fidelity(const QuadMesh& quads, const std::vector<double>& node_rho) {
  DensityFidelity fit;
  double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  long n = 0;
  for (const auto& q : quads.quads) {
    const double area = quad_surface_area(quads, q);
    const double rho = 0.25 * (node_rho[q[0]] + node_rho[q[1]] + node_rho[q[2]] + node_rho[q[3]]);
    if (!(area > 0) || !(rho > 0)) continue;
    const double x = std::log(rho), y = std::log(area);
    sx += x, sy += y, sxx += x * x, sxy += x * y, syy += y * y;
    ++n;
  }
  fit.quads = n;
  if (n < 3) return fit;
  const double vx = sxx - sx * sx / n, vy = syy - sy * sy / n, cxy = sxy - sx * sy / n;
  if (vx <= 1e-12 * n) return fit;  // uniform rho: no slope to measure
  fit.slope = cxy / vx;
  fit.intercept = (sy - fit.slope * sx) / n;
  fit.r_squared = vy > 0 ? cxy * cxy / (vx * vy) : 1.0;
  return fit;
}

}  // namespace otquad
