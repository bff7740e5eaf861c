#include "core/ot/ot_multilevel.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

#include <Eigen/QR>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/common/errors.h"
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

std::vector<QuadraticFit> quadratic_fits(const std::vector<Eigen::Vector2d>& coarse_points,
                                         const std::vector<double>& coarse_weights, const std::vector<int>& offsets,
                                         const std::vector<int>& neighbours) {
  const int nc = static_cast<int>(coarse_points.size());
  std::vector<QuadraticFit> fits(nc);
  tbb::parallel_for(tbb::blocked_range<int>(0, nc), [&](const tbb::blocked_range<int>& range) {
    std::vector<int> ring;
    Eigen::MatrixXd a;
    Eigen::VectorXd b;
    for (int c = range.begin(); c != range.end(); ++c) {
      QuadraticFit& fit = fits[c];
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
      fit.scale = std::sqrt(s2 / m);
      // Rows weighted by 1 / (1 + |z|^2): the nearer ring dominates. The centre enters exactly
      // (the fit is of w - w_c with no constant term), so the prolongation interpolates at y_c.
      const int columns = m >= 8 ? 5 : 2;
      a.resize(m, columns);
      b.resize(m);
      for (int r = 0; r < m; ++r) {
        const Eigen::Vector2d z = (coarse_points[ring[r]] - coarse_points[c]) / fit.scale;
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
        for (int q = 0; q < columns; ++q) fit.coefficients[q] = x[q];
      } else if (columns == 5) {
        Eigen::ColPivHouseholderQR<Eigen::MatrixXd> affine(a.leftCols(2));
        if (affine.rank() == 2) {
          const Eigen::VectorXd x = affine.solve(b);
          fit.coefficients[0] = x[0];
          fit.coefficients[1] = x[1];
        }
      }
    }
  });
  return fits;
}

std::vector<double> prolong_weights(const std::vector<Eigen::Vector2d>& coarse_points,
                                    const std::vector<double>& coarse_weights, const std::vector<int>& offsets,
                                    const std::vector<int>& neighbours, const std::vector<Eigen::Vector2d>& fine_points,
                                    const std::vector<int>& parent) {
  const std::vector<QuadraticFit> fits = quadratic_fits(coarse_points, coarse_weights, offsets, neighbours);
  std::vector<double> weights(fine_points.size());
  for (std::size_t i = 0; i < fine_points.size(); ++i) {
    const int c = parent[i];
    const Eigen::Vector2d z = (fine_points[i] - coarse_points[c]) / fits[c].scale;
    const auto& f = fits[c].coefficients;
    weights[i] = coarse_weights[c] + f[0] * z.x() + f[1] * z.y() + f[2] * z.x() * z.x() + f[3] * z.x() * z.y() +
                 f[4] * z.y() * z.y();
  }
  return weights;
}

namespace {

// Barycentric coordinates of p in the triangle (a, b, c); nullopt for a degenerate triangle.
std::optional<Eigen::Vector3d> barycentric(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                                           const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const double det = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
  if (std::abs(det) <= 1e-300) return std::nullopt;
  const double lb = ((p - a).x() * (c - a).y() - (p - a).y() * (c - a).x()) / det;
  const double lc = ((b - a).x() * (p - a).y() - (b - a).y() * (p - a).x()) / det;
  return Eigen::Vector3d(1 - lb - lc, lb, lc);
}

bool adjacent(const std::vector<int>& offsets, const std::vector<int>& neighbours, int i, int j) {
  return std::binary_search(neighbours.begin() + offsets[i], neighbours.begin() + offsets[i + 1], j);
}

}  // namespace

std::vector<Eigen::Vector2d> interpolate_linear(const std::vector<Eigen::Vector2d>& coarse_points,
                                                const std::vector<Eigen::Vector2d>& values,
                                                const std::vector<int>& offsets, const std::vector<int>& neighbours,
                                                const std::vector<Eigen::Vector2d>& fine_points,
                                                const std::vector<int>& parent) {
  std::vector<Eigen::Vector2d> out(fine_points.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, fine_points.size()), [&](const tbb::blocked_range<std::size_t>& range) {
    std::vector<int> centres;
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const Eigen::Vector2d& p = fine_points[i];
      const int c0 = parent[i];
      // The triangles around the parent, then around its neighbours: the nearest site need not
      // be a corner of the containing triangle. Among containing triangles the smallest (a
      // 3-cycle of the graph that is no face encloses faces); with none (outside the hull), the
      // least violated one extrapolates.
      centres.assign(1, c0);
      for (int l = offsets[c0]; l < offsets[c0 + 1]; ++l) centres.push_back(neighbours[l]);
      double best_violation = HUGE_VAL, best_area = HUGE_VAL;
      Eigen::Vector2d best = values[c0];
      for (std::size_t q = 0; q < centres.size(); ++q) {
        const int c = centres[q];
        for (int l = offsets[c]; l < offsets[c + 1]; ++l)
          for (int k = l + 1; k < offsets[c + 1]; ++k) {
            const int a = neighbours[l], b = neighbours[k];
            if (!adjacent(offsets, neighbours, a, b)) continue;
            const auto lambda = barycentric(p, coarse_points[c], coarse_points[a], coarse_points[b]);
            if (!lambda) continue;
            const double violation = std::max(0.0, -lambda->minCoeff());
            const double area = std::abs((coarse_points[a] - coarse_points[c]).x() * (coarse_points[b] - coarse_points[c]).y() -
                                         (coarse_points[a] - coarse_points[c]).y() * (coarse_points[b] - coarse_points[c]).x());
            if (violation < best_violation || (violation == best_violation && area < best_area)) {
              best_violation = violation;
              best_area = area;
              best = (*lambda)[0] * values[c] + (*lambda)[1] * values[a] + (*lambda)[2] * values[b];
            }
          }
        if (q == 0 && best_violation == 0) break;
      }
      out[i] = best;
    }
  });
  return out;
}

std::vector<Eigen::Vector2d> brenier_gradients(const std::vector<QuadraticFit>& fits) {
  std::vector<Eigen::Vector2d> gradients(fits.size());
  for (std::size_t c = 0; c < fits.size(); ++c)
    gradients[c] = Eigen::Vector2d(fits[c].coefficients[0], fits[c].coefficients[1]) / fits[c].scale;
  return gradients;
}

}  // namespace otquad::detail

namespace otquad {
namespace {

// The whole problem is checked before coarsening: the Hilbert sort and nearest-site queries
// misbehave on non-finite points.
void check_fine_problem(const OtProblem& problem, int coarse_points) {
  if (coarse_points < 1)
    throw InputError("ot-bad-resolution", "the coarse OT needs at least 1 point, got " + std::to_string(coarse_points));
  validate_ot_problem(problem);
}

// Every fine point's image under the coarse transport map: y - grad(w)(y) / 2 (as
// core/pipeline/brenier_positions.h), grad w from the coarse points' quadratic fits, interpolated
// linearly over the coarse regular triangulation at `coarse_weights`. Linear rather than each fine
// point's parent fit: neighbouring fits differ by the coarse weights' discrete part (of the order
// of a coarse cell's area), so the piecewise-quadratic prolonged weights jump between parents and
// their fine-scale gradient amplified that jump by the coarsening ratio (aphrodite_sub_221k,
// 6:1 coarsening: Figure-9 std 0.35 against 0.076 for the full solve).
std::vector<Eigen::Vector2d> mapped_points(const detail::CoarseLevel& level, const ConvexDomain& domain,
                                           const std::vector<double>& coarse_weights,
                                           const std::vector<Eigen::Vector2d>& fine) {
  detail::PowerDiagramEngine engine(level.points, domain);
  detail::PowerEvaluation evaluation;
  engine.evaluate(coarse_weights, evaluation);
  const std::vector<Eigen::Vector2d> gradients = detail::brenier_gradients(
      detail::quadratic_fits(level.points, coarse_weights, evaluation.offsets, evaluation.neighbours));
  std::vector<Eigen::Vector2d> out = detail::interpolate_linear(level.points, gradients, evaluation.offsets,
                                                                evaluation.neighbours, fine, level.parent);
  for (std::size_t i = 0; i < fine.size(); ++i) out[i] = fine[i] - 0.5 * out[i];
  return out;
}

}  // namespace

CoarseOtResult solve_coarse_ot(const OtProblem& problem, int coarse_points, const OtOptions& options,
                               const ProgressSink& progress, std::stop_token stop, const CoarseOtHook& on_iteration) {
  check_fine_problem(problem, coarse_points);
  const int n = static_cast<int>(problem.points.size());
  const int ratio = std::max(1, n / coarse_points);
  detail::CoarseLevel level = detail::coarsen(problem.points, problem.masses, ratio);
  OtProblem coarse;
  coarse.domain = problem.domain;
  coarse.points = level.points;
  coarse.masses = level.masses;
  OtIterationHook hook;
  if (on_iteration)
    hook = [&](const OtIteration& it, const std::vector<Eigen::Vector2d>&, const std::vector<double>& weights) {
      on_iteration(it, mapped_points(level, problem.domain, weights, problem.points));
    };
  CoarseOtResult out;
  out.coarse = solve_semi_discrete_ot(coarse, options, progress, stop, hook);
  out.positions = mapped_points(level, problem.domain, out.coarse.weights, problem.points);
  out.picked = std::move(level.picked);
  return out;
}

}  // namespace otquad
