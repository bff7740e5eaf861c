#include "tests/support/landmarks.h"

#include <Eigen/Eigenvalues>

#include "core/mesh/topology.h"
#include "core/mesh/validate.h"

namespace otquad::testing {

int protruding_vertex(const PolygonSoup& soup) {
  std::vector<int> input_vertex;
  const TriMesh mesh = to_tri_mesh(soup, &input_vertex);
  const std::vector<int> loop = boundary_loop(mesh);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int v : loop) mean += mesh.positions[v];
  mean /= static_cast<double>(loop.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int v : loop) cov += (mesh.positions[v] - mean) * (mesh.positions[v] - mean).transpose();
  const Eigen::Vector3d normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  int best_pos = 0, best_neg = 0;
  double max_d = 0, min_d = 0;
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    const double d = (mesh.positions[i] - mean).dot(normal);
    if (d > max_d) max_d = d, best_pos = i;
    if (d < min_d) min_d = d, best_neg = i;
  }
  return input_vertex[max_d >= -min_d ? best_pos : best_neg];
}

double bounding_diagonal(const PolygonSoup& soup) {
  Eigen::Vector3d lo = soup.positions[0], hi = soup.positions[0];
  for (const auto& p : soup.positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).norm();
}

GaussianBump nose_bump(const PolygonSoup& soup, double amplitude) {
  return {std::nullopt, protruding_vertex(soup), 0.08 * bounding_diagonal(soup), amplitude};
}

}  // namespace otquad::testing
