#include "core/pipeline/brenier_positions.h"

#include <algorithm>

#include <Eigen/Dense>

namespace otquad {

// Why not centroids: a power cell's centroid is offset from its site by an amount that depends on
// the cell's own shape, so on an irregular scan the centroid mesh carries cell-scale noise into
// every triangle's area. The semi-discrete solution samples a smooth convex potential (the
// continuous Brenier map is smooth for smooth densities); differentiating a local quadratic fit
// of it gives positions whose triangles carry their share of the area far more evenly.
std::vector<Eigen::Vector2d> brenier_positions(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& sites,
                                               const std::vector<double>& weights) {
  const int n = mesh.num_vertices();
  std::vector<std::vector<int>> ring(n);
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) {
      ring[f[k]].push_back(f[(k + 1) % 3]);
      ring[f[k]].push_back(f[(k + 2) % 3]);
    }
  for (auto& r : ring) {
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
  }
  std::vector<Eigen::Vector2d> out(n);
  std::vector<int> stencil;
  for (int i = 0; i < n; ++i) {
    stencil.assign(ring[i].begin(), ring[i].end());
    for (int j : ring[i]) stencil.insert(stencil.end(), ring[j].begin(), ring[j].end());
    std::sort(stencil.begin(), stencil.end());
    stencil.erase(std::unique(stencil.begin(), stencil.end()), stencil.end());
    stencil.erase(std::remove(stencil.begin(), stencil.end(), i), stencil.end());
    // w(y_i + d) - w_i = g.d + d^T C d : 5 unknowns, scaled by the stencil radius for conditioning.
    double radius = 0;
    for (int j : stencil) radius = std::max(radius, (sites[j] - sites[i]).norm());
    Eigen::MatrixXd a(stencil.size(), 5);
    Eigen::VectorXd b(stencil.size());
    for (size_t r = 0; r < stencil.size(); ++r) {
      const Eigen::Vector2d d = (sites[stencil[r]] - sites[i]) / radius;
      a.row(r) << d.x(), d.y(), d.x() * d.x(), d.x() * d.y(), d.y() * d.y();
      b[r] = weights[stencil[r]] - weights[i];
    }
    const Eigen::VectorXd c = a.colPivHouseholderQr().solve(b);
    const Eigen::Vector2d grad(c[0] / radius, c[1] / radius);
    out[i] = sites[i] - 0.5 * grad;
  }
  return out;
}

}  // namespace otquad
