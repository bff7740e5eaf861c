#include "core/conformal/cetm_newton.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/common/timer.h"
#include "core/conformal/laplacian_system.h"
#include "core/conformal/triangle_metric.h"

namespace otquad::conformal_detail {

namespace {

constexpr double kMaxLogSpread = 4.0;  // max spread (max - min) of the log scale step
// Relative PCG tolerances. (1e-1 rather than 1e-2 far from the solution saves aphrodite_sub_221k
// ~5 of its ~60 solves but changes camelhead_11k's flat splits, 25 -> 27, and its fallback map.)
constexpr double kMinLinearTolerance = 1e-9, kMaxLinearTolerance = 1e-2;
// A linear residual whose 2-norm (a bound on each free vertex's entry) is below this share of the
// angle tolerance is all the last step needs; a tighter solve there was wasted (aphrodite_sub_221k's
// last step 8 -> 2 solves, alex_face_21k's 14 -> 6, final angle errors still ~1e-11). Should the
// step fall short, the convergence test simply asks for one more.
constexpr double kLinearShareOfTolerance = 0.5;
constexpr int kMaxPcgIterations = 20;
constexpr int kGrain = 8192;  // faces or vertices per parallel task
constexpr int kMaxLineSearchTrials = 60;

struct Evaluation {
  std::vector<double> residual;  // Theta - angle sum, per vertex
  double max_error = 0, norm2 = 0;
  int degenerate_faces = 0;
};

class CetmProblem {
 public:
  CetmProblem(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<double>& lengths0,
              const std::vector<double>& target, LaplacianSystem& system)
      : mesh_(mesh), topology_(topology), lengths0_(lengths0), target_(target), system_(&system) {
    const auto& column = system.column();
    fixed_ = static_cast<int>(std::find(column.begin(), column.end(), -1) - column.begin());
    // Per vertex, its corners (3 f + k) in face order.
    const int n = mesh.num_vertices(), m = mesh.num_faces();
    corner_start_.assign(n + 1, 0);
    for (const auto& t : mesh.faces)
      for (int v : t) ++corner_start_[v + 1];
    for (int v = 0; v < n; ++v) corner_start_[v + 1] += corner_start_[v];
    corners_.resize(3 * static_cast<size_t>(m));
    std::vector<int> fill(corner_start_.begin(), corner_start_.end() - 1);
    for (int f = 0; f < m; ++f)
      for (int k = 0; k < 3; ++k) corners_[fill[mesh.faces[f][k]]++] = 3 * f + k;
    // Per edge, the corners opposite it in the order of its faces.
    edge_corners_.assign(topology.edge_faces.size(), {-1, -1});
    for (int f = 0; f < m; ++f)
      for (int k = 0; k < 3; ++k) {
        const int e = topology.face_edges[f][k];
        edge_corners_[e][topology.edge_faces[e][0] == f ? 0 : 1] = 3 * f + k;
      }
  }
  int fixed_vertex() const { return fixed_; }

  // Angle sums at u (and the Hessian into the system when asked).
  Evaluation evaluate(const std::vector<double>& u, bool hessian) {
    const int n = mesh_.num_vertices(), m = mesh_.num_faces();
    scale_.resize(n);
    angle_.resize(3 * static_cast<size_t>(m));
    cot_.resize(3 * static_cast<size_t>(m));
    degenerate_.resize(m);
    // The angles (the cost: square roots and arc tangents) in parallel, the sums serially (they
    // scatter to shared vertices and edges), which also keeps them deterministic.
    tbb::parallel_for(tbb::blocked_range<int>(0, n, kGrain), [&](const tbb::blocked_range<int>& range) {
      for (int v = range.begin(); v < range.end(); ++v) scale_[v] = std::exp(0.5 * u[v]);
    });
    tbb::parallel_for(tbb::blocked_range<int>(0, m, kGrain), [&](const tbb::blocked_range<int>& range) {
      for (int f = range.begin(); f < range.end(); ++f) {
        const auto& t = mesh_.faces[f];
        const auto& fe = topology_.face_edges[f];
        std::array<double, 3> l;
        for (int k = 0; k < 3; ++k) l[k] = lengths0_[fe[k]] * scale_[t[(k + 1) % 3]] * scale_[t[(k + 2) % 3]];
        const TriangleAngles a = triangle_angles(l);
        for (int k = 0; k < 3; ++k) angle_[3 * f + k] = a.angle[k], cot_[3 * f + k] = a.cot[k];
        degenerate_[f] = a.degenerate;
      }
    });
    // The sums gather per vertex and per edge (in parallel), adding in face order as a scatter
    // over the faces would: the same values to the last bit, and deterministic.
    Evaluation ev;
    ev.residual.resize(n);
    tbb::parallel_for(tbb::blocked_range<int>(0, n, kGrain), [&](const tbb::blocked_range<int>& range) {
      for (int v = range.begin(); v < range.end(); ++v) gather_vertex(v, hessian, ev.residual[v]);
    });
    if (hessian) {
      const int num_edges = static_cast<int>(topology_.edge_faces.size());
      tbb::parallel_for(tbb::blocked_range<int>(0, num_edges, kGrain), [&](const tbb::blocked_range<int>& range) {
        for (int e = range.begin(); e < range.end(); ++e) system_->set_edge(e, edge_weight(e));
      });
    }
    for (const char d : degenerate_) ev.degenerate_faces += d;
    for (int v = 0; v < n; ++v) {
      ev.max_error = std::max(ev.max_error, std::abs(ev.residual[v]));
      if (v != fixed_) ev.norm2 += ev.residual[v] * ev.residual[v];
    }
    ev.norm2 = std::sqrt(ev.norm2);
    return ev;
  }

  LaplacianSystem& system() { return *system_; }

  // Vertex v's residual from the last angles and, when asked, its Hessian diagonal (the weights of
  // its two edges in each face, in face and then edge order).
  void gather_vertex(int v, bool hessian, double& residual) const {
    double r = target_[v], diagonal = 0;
    for (int i = corner_start_[v]; i < corner_start_[v + 1]; ++i) {
      const int c = corners_[i], first = c - c % 3;
      r -= angle_[c];
      if (hessian)
        for (int k = first; k < first + 3; ++k)
          if (k != c) diagonal += 0.5 * cot_[k];
    }
    residual = r;
    if (hessian) system_->set_diagonal(v, diagonal);
  }

  // Edge e's cotangent weight from the last angles (its faces in face order).
  double edge_weight(int e) const {
    double w = 0;
    for (int c : edge_corners_[e])
      if (c >= 0) w += 0.5 * cot_[c];
    return w;
  }

  // Of the last evaluation, which must be of an accepted iterate: the number of flat triangles,
  // and the longest run of consecutive iterates any one of them has stayed flat.
  std::array<int, 2> update_flat_runs() {
    const int m = static_cast<int>(degenerate_.size());
    flat_run_.resize(m, 0);
    int count = 0, longest = 0;
    for (int f = 0; f < m; ++f) {
      const double* a = &angle_[3 * static_cast<size_t>(f)];
      const bool flat = a[0] > std::numbers::pi - kNearFlatAngle || a[1] > std::numbers::pi - kNearFlatAngle ||
                        a[2] > std::numbers::pi - kNearFlatAngle;
      flat_run_[f] = flat ? flat_run_[f] + 1 : 0;
      count += flat;
      longest = std::max(longest, flat_run_[f]);
    }
    return {count, longest};
  }

  Eigen::VectorXd free_part(const std::vector<double>& per_vertex) const {
    Eigen::VectorXd x(system_->size());
    const auto& column = system_->column();
    for (size_t v = 0; v < per_vertex.size(); ++v)
      if (column[v] >= 0) x[column[v]] = per_vertex[v];
    return x;
  }

  std::vector<double> lengths(const std::vector<double>& u) const {
    const int num_edges = static_cast<int>(lengths0_.size());
    std::vector<double> out(num_edges);
    tbb::parallel_for(tbb::blocked_range<int>(0, num_edges, kGrain), [&](const tbb::blocked_range<int>& range) {
      for (int e = range.begin(); e < range.end(); ++e) {
        const auto [a, b] = topology_.edge_vertices[e];
        out[e] = lengths0_[e] * std::exp(0.5 * (u[a] + u[b]));
      }
    });
    return out;
  }

 private:
  const TriMesh& mesh_;
  const EdgeTopology& topology_;
  const std::vector<double>& lengths0_;
  const std::vector<double>& target_;
  LaplacianSystem* system_;
  int fixed_ = -1;
  std::vector<double> scale_;
  // Of the last evaluation, per corner 3 f + k (a triangle's corners side by side, read together
  // by the gathers): its angle and cotangent; per face, whether it is degenerate. Flat arrays
  // rather than one TriangleAngles per face: the vertex and edge gathers read scattered corners,
  // and the edge gather no longer looks its corner up in face_edges (edge_corners_).
  std::vector<double> angle_, cot_;
  std::vector<char> degenerate_;
  std::vector<std::array<int, 2>> edge_corners_;  // per edge, its faces' corners opposite it (-1: none)
  std::vector<int> flat_run_;           // per face, consecutive accepted iterates it was flat in
  std::vector<int> corner_start_, corners_;  // per vertex, its corners 3 f + k (compressed rows)
};

// The (face, corner) pairs with an angle above pi - kNearFlatAngle under `lengths`, in face order.
std::vector<std::array<int, 2>> flat_corners(const TriMesh& mesh, const EdgeTopology& topology,
                                             const std::vector<double>& lengths) {
  const int m = mesh.num_faces();
  std::vector<char> flat(m);  // bit k: corner k (the angles in parallel, the list in face order)
  tbb::parallel_for(tbb::blocked_range<int>(0, m, kGrain), [&](const tbb::blocked_range<int>& range) {
    for (int f = range.begin(); f < range.end(); ++f) {
      const auto& fe = topology.face_edges[f];
      const TriangleAngles a = triangle_angles({lengths[fe[0]], lengths[fe[1]], lengths[fe[2]]});
      char bits = 0;
      for (int k = 0; k < 3; ++k)
        if (a.angle[k] > std::numbers::pi - kNearFlatAngle) bits |= static_cast<char>(1 << k);
      flat[f] = bits;
    }
  });
  std::vector<std::array<int, 2>> out;
  for (int f = 0; f < m; ++f)
    for (int k = 0; k < 3; ++k)
      if (flat[f] & (1 << k)) out.push_back({f, k});
  return out;
}

}  // namespace

std::vector<double> scaled_lengths(const TriMesh& mesh, const EdgeTopology& topology, double scale) {
  std::vector<double> lengths(topology.edge_vertices.size());
  for (size_t e = 0; e < lengths.size(); ++e) {
    const auto [a, b] = topology.edge_vertices[e];
    lengths[e] = scale * (mesh.positions[a] - mesh.positions[b]).norm();
  }
  return lengths;
}

std::unique_ptr<LaplacianSystem> make_cetm_system(const TriMesh& mesh, const EdgeTopology& topology,
                                                  int fixed_vertex, std::vector<int> ordering) {
  std::vector<int> column(mesh.num_vertices());
  int next = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v) column[v] = v == fixed_vertex ? -1 : next++;
  return std::make_unique<LaplacianSystem>(topology.edge_vertices, std::move(column), std::move(ordering));
}

std::vector<int> extended_ordering(const LaplacianSystem& old, int fixed_vertex, int num_vertices) {
  const std::vector<int>& column = old.column();
  if (fixed_vertex < 0 || fixed_vertex >= static_cast<int>(column.size()) || column[fixed_vertex] >= 0) return {};
  std::vector<int> ordering = old.ordering();
  if (num_vertices - 1 - static_cast<int>(ordering.size()) > kMaxAppendedColumns) return {};
  if (!ordering.empty())
    for (int c = static_cast<int>(ordering.size()); c < num_vertices - 1; ++c) ordering.push_back(c);
  return ordering;
}

void assemble_initial_hessian(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<double>& lengths0,
                              LaplacianSystem& system) {
  const std::vector<double> zero(mesh.num_vertices(), 0.0);  // u, and a target the Hessian ignores
  CetmProblem problem(mesh, topology, lengths0, zero, system);
  problem.evaluate(zero, true);
}

CetmResult solve_cetm(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<double>& lengths0,
                      const std::vector<double>& target, const std::vector<double>& initial_u,
                      LaplacianSystem& system, const CetmOptions& options, const ProgressSink& progress,
                      const std::stop_token& stop) {
  CetmProblem problem(mesh, topology, lengths0, target, system);
  CetmResult result;
  const int n = mesh.num_vertices();
  std::vector<double> u = initial_u.empty() ? std::vector<double>(n, 0.0) : initial_u, trial(n);
  u[problem.fixed_vertex()] = 0.0;
  Evaluation ev = problem.evaluate(u, true);
  const auto& column = problem.system().column();

  for (int it = 0;; ++it) {
    const Timer step_timer;
    result.iterations = it;
    report_progress(progress, {"conformal", it, ev.max_error});
    throw_if_stopped(stop);
    if (!std::isfinite(ev.max_error)) {
      result.failure = "non-finite angle sums";
      break;
    }
    if (ev.max_error < options.angle_tolerance) {
      result.converged = true;
      break;
    }
    const auto [flat, flat_run] = problem.update_flat_runs();
    const bool persistent =
        flat_run >= kPersistentFlatIterates && ev.max_error < kPersistentFlatError && flat <= kMaxPersistentFlat;
    if (options.stop_at_flat && flat > 0 && (ev.max_error < kFlatCheckError || persistent)) {
      result.stopped_at_flat = true;
      break;
    }
    if (it >= options.max_iterations) {
      result.failure = "no convergence in " + std::to_string(it) + " Newton iterations (max angle error " +
                       std::to_string(ev.max_error) + ")";
      break;
    }
    // Inexact Newton: the step solves H d = -r by conjugate gradients preconditioned with the last
    // factorization, refactorizing only when that stops working. The forcing term follows the
    // angle error (loose far away, tight near the end), which keeps the fast final convergence,
    // but not below what the angle tolerance needs.
    const Eigen::VectorXd rhs = -problem.free_part(ev.residual);
    const double sufficient = kLinearShareOfTolerance * options.angle_tolerance / ev.norm2;
    const double linear_tolerance =
        std::clamp(std::max(0.1 * ev.max_error, sufficient), kMinLinearTolerance, kMaxLinearTolerance);
    Eigen::VectorXd d;
    LaplacianSystem& hessian = problem.system();
    NewtonStep record;
    record.max_error = ev.max_error;
    record.flat_faces = flat;
    record.degenerate_faces = ev.degenerate_faces;
    if (hessian.has_factorization()) record.pcg_iterations = 0;
    if (!hessian.has_factorization() ||
        !hessian.solve_preconditioned(rhs, d, linear_tolerance, kMaxPcgIterations, &record.pcg_iterations)) {
      record.refactorized = true;
      if (hessian.factorize() < 0) {
        result.failure = "Hessian not positive definite even with a diagonal shift";
        break;
      }
      d = hessian.solve(rhs);
    }
    if (!d.allFinite()) {
      result.failure = "non-finite Newton step";
      break;
    }

    // Backtracking: accept a step when the residual norm drops, or when the directional derivative
    // of the convex energy, slope(t) = residual(u + t d) . d, is still <= 0 (the energy then
    // decreased). A rejected t has slope > 0, past the minimum along d: the next trial is where the
    // secant through slope(0) < 0 and slope(t) vanishes, kept within [0.05 t, 0.8 t] (halving cost
    // several evaluations when the slope is far from linear near triangles about to degenerate).
    // A step whose spread max - min exceeds kMaxLogSpread is cut back first: far from the solution
    // a nearly singular Hessian can propose steps that overflow the lengths. The cap is on the
    // spread (the fixed vertex moves by 0), so it does not depend on which vertex is fixed.
    const double spread = std::max(d.maxCoeff(), 0.0) - std::min(d.minCoeff(), 0.0);
    double step = spread > kMaxLogSpread ? kMaxLogSpread / spread : 1.0;
    record.capped = spread > kMaxLogSpread;
    double slope0 = 0;
    for (int v = 0; v < n; ++v)
      if (column[v] >= 0) slope0 += ev.residual[v] * d[column[v]];
    bool accepted = false;
    Evaluation next;
    for (int trial_count = 0; trial_count < kMaxLineSearchTrials && step > 1e-14; ++trial_count) {
      record.trials = trial_count + 1;
      for (int v = 0; v < n; ++v) trial[v] = column[v] >= 0 ? u[v] + step * d[column[v]] : u[v];
      next = problem.evaluate(trial, true);  // the accepted trial leaves its Hessian in place
      if (!std::isfinite(next.norm2)) {
        step *= 0.5;
        continue;
      }
      double slope = 0;
      for (int v = 0; v < n; ++v)
        if (column[v] >= 0) slope += next.residual[v] * d[column[v]];
      if (next.norm2 < ev.norm2 || slope <= 0) {
        accepted = true;
        break;
      }
      const double secant = slope0 < 0 ? -slope0 / (slope - slope0) : 0.5;
      step *= std::clamp(secant, 0.05, 0.8);
    }
    if (!accepted) {
      result.failure = "line search stalled at max angle error " + std::to_string(ev.max_error);
      break;
    }
    u.swap(trial);
    ev = std::move(next);
    record.step = step;
    record.seconds = step_timer.seconds();
    result.trace.push_back(record);
  }
  result.max_angle_error = ev.max_error;
  result.degenerate_faces = ev.degenerate_faces;
  result.lengths = problem.lengths(u);
  result.flat_corners = flat_corners(mesh, topology, result.lengths);
  result.u = std::move(u);
  return result;
}

}  // namespace otquad::conformal_detail
