#include "core/conformal/distortion.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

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

MapDistortion measure_distortion(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv) {
  const int m = mesh.num_faces();
  std::vector<double> area3(m), area2(m), qc(m);
  tbb::parallel_for(tbb::blocked_range<int>(0, m, 8192), [&](const tbb::blocked_range<int>& range) {
    for (int f = range.begin(); f < range.end(); ++f) {
      const auto& t = mesh.faces[f];
      const auto &p0 = mesh.positions[t[0]], &p1 = mesh.positions[t[1]], &p2 = mesh.positions[t[2]];
      area3[f] = 0.5 * (p1 - p0).cross(p2 - p0).norm();
      area2[f] = triangle_area_2d(uv[t[0]], uv[t[1]], uv[t[2]]);
      qc[f] = quasi_conformal_ratio(p0, p1, p2, uv[t[0]], uv[t[1]], uv[t[2]]);
    }
  });
  double total3 = 0, total2 = 0;  // serially: the same sums on every run
  for (int f = 0; f < m; ++f) total3 += area3[f], total2 += area2[f];
  std::vector<double> log_ratio(m);
  tbb::parallel_for(tbb::blocked_range<int>(0, m, 8192), [&](const tbb::blocked_range<int>& range) {
    for (int f = range.begin(); f < range.end(); ++f) log_ratio[f] = std::log((area2[f] / total2) / (area3[f] / total3));
  });
  // Each summary sorts its 2 x #V values: side by side.
  MapDistortion out;
  tbb::parallel_invoke([&] { out.quasi_conformal = summarize(std::move(qc)); },
                       [&] { out.log_area_ratio = summarize(std::move(log_ratio)); });
  return out;
}

double area_scale_spread(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv) {
  std::vector<double> a3(mesh.num_vertices(), 0.0), a2(mesh.num_vertices(), 0.0);
  for (const auto& t : mesh.faces) {
    const auto &p0 = mesh.positions[t[0]], &p1 = mesh.positions[t[1]], &p2 = mesh.positions[t[2]];
    const double s3 = 0.5 * (p1 - p0).cross(p2 - p0).norm();
    const double s2 = triangle_area_2d(uv[t[0]], uv[t[1]], uv[t[2]]);
    for (int v : t) a3[v] += s3, a2[v] += s2;
  }
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (!(a3[v] > 0) || !(a2[v] > 0)) continue;
    const double u = 0.5 * std::log(a2[v] / a3[v]);  // area scales by e^{2u}
    lo = std::min(lo, u), hi = std::max(hi, u);
  }
  return hi >= lo ? hi - lo : 0.0;
}

}  // namespace otquad::conformal_detail
