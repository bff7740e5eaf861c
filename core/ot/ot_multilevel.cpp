#include "core/ot/ot_multilevel.h"

#include <algorithm>
#include <cmath>

#include <Eigen/QR>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/ot/power_diagram_engine.h"

namespace otquad::detail {

CoarseLevel coarsen(const std::vector<Eigen::Vector2d>& points, const std::vector<double>& masses, int ratio) {
  const std::vector<int> order = hilbert_order(points);
  CoarseLevel level;
  // The middle point of each run of `ratio` consecutive points along the curve.
  for (std::size_t k = static_cast<std::size_t>(ratio / 2); k < order.size(); k += static_cast<std::size_t>(ratio))
  {
    level.points.push_back(points[order[k]]);
    level.picked.push_back(order[k]);
  }
  if (level.points.empty()) {
    level.points.push_back(points[order[0]]);
    level.picked.push_back(order[0]);
  }
  std::vector<Eigen::Vector2d> queries;
  queries.reserve(points.size());
  for (int i : order) queries.push_back(points[i]);
  const std::vector<int> nearest = nearest_sites(level.points, queries);
  level.parent.assign(points.size(), 0);
  level.masses.assign(level.points.size(), 0.0);
  for (std::size_t k = 0; k < order.size(); ++k) {
    level.parent[order[k]] = nearest[k];
    level.masses[nearest[k]] += masses[order[k]];
  }
  return level;
}

std::vector<double> prolong_weights(const std::vector<Eigen::Vector2d>& coarse_points,
                                    const std::vector<double>& coarse_weights, const std::vector<int>& offsets,
                                    const std::vector<int>& neighbours, const std::vector<Eigen::Vector2d>& fine_points,
                                    const std::vector<int>& parent) {
  const int nc = static_cast<int>(coarse_points.size());
  // Per coarse point: the fit's coefficients for w(y_c + s z) - w_c in the basis
  // (z_x, z_y, z_x^2, z_x z_y, z_y^2), and the scale s.
  std::vector<Eigen::Matrix<double, 5, 1>> fit(nc, Eigen::Matrix<double, 5, 1>::Zero());
  std::vector<double> scale(nc, 1.0);
  tbb::parallel_for(tbb::blocked_range<int>(0, nc), [&](const tbb::blocked_range<int>& range) {
    std::vector<int> ring;
    Eigen::MatrixXd a;
    Eigen::VectorXd b;
    for (int c = range.begin(); c != range.end(); ++c) {
      ring.assign(1, c);
      constexpr int kRings = 2;  // 1 and 3 rings left 3x more fine cells empty on Alex
      for (int r = 0; r < kRings; ++r) {
        const std::size_t size = ring.size();
        for (std::size_t q = 0; q < size; ++q)
          for (int l = offsets[ring[q]]; l < offsets[ring[q] + 1]; ++l) ring.push_back(neighbours[l]);
        std::sort(ring.begin(), ring.end());
        ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
      }
      ring.erase(std::remove(ring.begin(), ring.end(), c), ring.end());
      const int m = static_cast<int>(ring.size());
      if (m < 2) continue;  // constant
      double s2 = 0;
      for (int j : ring) s2 += (coarse_points[j] - coarse_points[c]).squaredNorm();
      const double s = std::sqrt(s2 / m);
      scale[c] = s;
      // Rows weighted by 1 / (1 + |z|^2): the nearer ring dominates. The centre enters exactly
      // (the fit is of w - w_c with no constant term), so the prolongation interpolates at y_c.
      const int columns = m >= 8 ? 5 : 2;
      a.resize(m, columns);
      b.resize(m);
      for (int r = 0; r < m; ++r) {
        const Eigen::Vector2d z = (coarse_points[ring[r]] - coarse_points[c]) / s;
        const double omega = 1.0 / (1.0 + z.squaredNorm());
        a(r, 0) = omega * z.x();
        a(r, 1) = omega * z.y();
        if (columns == 5) {
          a(r, 2) = omega * z.x() * z.x();
          a(r, 3) = omega * z.x() * z.y();
          a(r, 4) = omega * z.y() * z.y();
        }
        b[r] = omega * (coarse_weights[ring[r]] - coarse_weights[c]);
      }
      Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
      if (qr.rank() == columns) {
        const Eigen::VectorXd x = qr.solve(b);
        for (int q = 0; q < columns; ++q) fit[c][q] = x[q];
      } else if (columns == 5) {
        Eigen::ColPivHouseholderQR<Eigen::MatrixXd> affine(a.leftCols(2));
        if (affine.rank() == 2) {
          const Eigen::VectorXd x = affine.solve(b);
          fit[c][0] = x[0];
          fit[c][1] = x[1];
        }
      }
    }
  });
  std::vector<double> weights(fine_points.size());
  for (std::size_t i = 0; i < fine_points.size(); ++i) {
    const int c = parent[i];
    const Eigen::Vector2d z = (fine_points[i] - coarse_points[c]) / scale[c];
    const auto& f = fit[c];
    weights[i] = coarse_weights[c] + f[0] * z.x() + f[1] * z.y() + f[2] * z.x() * z.x() + f[3] * z.x() * z.y() +
                 f[4] * z.y() * z.y();
  }
  return weights;
}

}  // namespace otquad::detail
