#include "core/conformal/disk_map.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <future>
#include <limits>
#include <numbers>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/QR>

#include "core/common/errors.h"
#include "core/common/serial_cholmod.h"
#include "core/common/timer.h"
#include "core/conformal/cetm_newton.h"
#include "core/conformal/distortion.h"
#include "core/conformal/harmonic_fallback.h"
#include "core/conformal/laplacian_system.h"
#include "core/conformal/layout.h"
#include "core/conformal/refine.h"
#include "core/conformal/triangle_metric.h"
#include "core/mesh/parameterization_check.h"
#include "core/mesh/topology.h"

namespace otquad {

namespace {

using namespace conformal_detail;
using Complex = std::complex<double>;

constexpr double kTwoPi = 2.0 * std::numbers::pi;

constexpr int kMaxFlatRounds = 2;        // refinement rounds for triangles flat in the conformal metric
constexpr int kMaxCentringSteps = 30;    // Moebius fixed-point steps
constexpr double kCentringTolerance = 1e-6;
constexpr int kAndersonMemory = 5;       // curvature iterates the acceleration combines
// A round's angle tolerance, relative to its curvature change (x mean kappa): small enough that the
// solve's error does not disturb the next curvature, large enough to stop after ~1 Newton step.
constexpr double kRoundTolerance = 1e-2;
// Curvature change (relative to the mean) below which a flat triangle is split without converging
// further: the flat triangles are then those of the final metric.
constexpr double kSplitChange = 5e-2;
// Safety factor on the predicted next curvature change: a wrong prediction costs a full solve.
constexpr double kPredictionMargin = 2.0;

// Anderson acceleration (type II, Walker-Ni 2011) of the curvature fixed point kappa -> G(kappa).
// The plain iteration contracts each boundary Fourier mode k >= 2 by ~1/k (a flat metric of a disk
// with boundary length density 1 + e cos k theta re-sets it to 1 + (e/k) cos k theta), so the error
// only halves per round; the slow modes are few and nearly linear, which is what Anderson removes.
// Mode 1 is neutral (the Moebius freedom) and is left to the centring.
class CurvatureAccelerator {
 public:
  explicit CurvatureAccelerator(int memory) : memory_(memory) {}

  // The next kappa from the current one and its image G(kappa). Combinations of curvatures summing
  // to 2pi keep that sum; a combination with a non-positive kappa (or a wild one) is replaced by
  // the plain step, and the history restarts.
  std::vector<double> next(const std::vector<double>& kappa, const std::vector<double>& image) {
    const Eigen::Map<const Eigen::VectorXd> x(kappa.data(), static_cast<Eigen::Index>(kappa.size()));
    const Eigen::Map<const Eigen::VectorXd> gx(image.data(), static_cast<Eigen::Index>(image.size()));
    const Eigen::VectorXd g = gx - x;
    if (last_x_.size() == x.size()) {
      dx_.push_back(x - last_x_);
      dg_.push_back(g - last_g_);
      if (static_cast<int>(dx_.size()) > memory_) dx_.erase(dx_.begin()), dg_.erase(dg_.begin());
    }
    last_x_ = x;
    last_g_ = g;
    if (dx_.empty()) return image;
    const Eigen::Index nb = x.size(), k = static_cast<Eigen::Index>(dx_.size());
    Eigen::MatrixXd dg(nb, k), dx(nb, k);
    for (Eigen::Index j = 0; j < k; ++j) dg.col(j) = dg_[j], dx.col(j) = dx_[j];
    const Eigen::VectorXd gamma = dg.colPivHouseholderQr().solve(g);
    Eigen::VectorXd out = x + g - (dx + dg) * gamma;
    if (!out.allFinite() || out.minCoeff() <= 0 || gamma.lpNorm<Eigen::Infinity>() > kMaxCoefficient) {
      dx_.clear(), dg_.clear();
      return image;
    }
    return {out.data(), out.data() + out.size()};
  }

 private:
  static constexpr double kMaxCoefficient = 1e3;
  int memory_;
  Eigen::VectorXd last_x_, last_g_;
  std::vector<Eigen::VectorXd> dx_, dg_;
};

void fill_distortion(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv, DiskMapReport& report) {
  const MapDistortion d = measure_distortion(mesh, uv);
  report.quasi_conformal = d.quasi_conformal;
  report.log_area_ratio = d.log_area_ratio;
  report.log_scale_spread = area_scale_spread(mesh, uv);
}

// A boundary vertex with a single triangle would need an angle of pi - kappa ~ pi there: split the
// triangle's edge opposite it (an interior edge unless the mesh is one triangle).
std::vector<EdgeSplit> ear_splits(const TriMesh& mesh, const std::vector<int>& loop) {
  std::vector<int> count(mesh.num_vertices(), 0), face_of(mesh.num_vertices(), -1);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int v : mesh.faces[f]) ++count[v], face_of[v] = f;
  std::vector<EdgeSplit> splits;
  for (int v : loop) {
    if (count[v] != 1) continue;
    const auto& t = mesh.faces[face_of[v]];
    const int k = t[0] == v ? 0 : t[1] == v ? 1 : 2;
    if (mesh.num_faces() == 1)
      throw InputError("too-small", "the mesh is a single triangle at boundary vertex " + std::to_string(v));
    splits.push_back({t[(k + 1) % 3], t[(k + 2) % 3], 0.5});
  }
  return splits;
}

// kappa_i = 2pi (half the lengths of the two boundary edges at i) / boundary length.
std::vector<double> boundary_curvature(const std::vector<int>& edges, const std::vector<double>& lengths) {
  const int nb = static_cast<int>(edges.size());
  double total = 0;
  for (int e : edges) total += lengths[e];
  std::vector<double> kappa(nb);
  for (int i = 0; i < nb; ++i) kappa[i] = kTwoPi * 0.5 * (lengths[edges[(i + nb - 1) % nb]] + lengths[edges[i]]) / total;
  return kappa;
}

// Angles of the boundary loop's image seen from the origin, unwrapped; empty unless they increase
// strictly and wind once counter-clockwise.
std::vector<double> increasing_angles(const std::vector<Eigen::Vector2d>& uv, const std::vector<int>& loop) {
  std::vector<double> phi(loop.size());
  double total = 0;
  for (size_t i = 0; i < loop.size(); ++i) {
    const Eigen::Vector2d& p = uv[loop[i]];
    phi[i] = std::atan2(p.y(), p.x());
    if (i == 0) continue;
    double d = phi[i] - std::atan2(uv[loop[i - 1]].y(), uv[loop[i - 1]].x());
    d = std::remainder(d, kTwoPi);
    if (!(d > 0)) return {};
    total += d;
    phi[i] = phi[i - 1] + d;
  }
  double last = std::remainder(std::atan2(uv[loop[0]].y(), uv[loop[0]].x()) - std::atan2(uv[loop.back()].y(), uv[loop.back()].x()), kTwoPi);
  if (!(last > 0) || std::abs(total + last - kTwoPi) > 1e-6) return {};
  return phi;
}

// Edge weights of the flat metric `lengths`: half the cotangents of the angles opposite each edge.
std::vector<double> cotan_weights(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<double>& lengths) {
  std::vector<double> w(topology.edge_vertices.size(), 0.0);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const auto& fe = topology.face_edges[f];
    const std::array<double, 3> cot = triangle_cotangents({lengths[fe[0]], lengths[fe[1]], lengths[fe[2]]});
    for (int k = 0; k < 3; ++k) w[fe[k]] += 0.5 * cot[k];
  }
  return w;
}

// Factorizes, in `system` (the Newton system of the same mesh, whose one eliminated vertex is on
// the boundary), the interior problem of the map with edge weights `w` (symmetric) and the
// boundary fixed: boundary rows become identity rows (their couplings go to the right-hand side,
// solve_interior), which keeps the sparsity pattern, so CHOLMOD's symbolic analysis is reused (a
// fresh one cost as much as the numeric factorization). False when not positive definite
// (negative weights dominate).
bool factorize_interior(const EdgeTopology& topology, const std::vector<char>& on_boundary,
                        const std::vector<double>& w, LaplacianSystem& system) {
  const std::vector<int>& column = system.column();
  system.clear();
  for (size_t v = 0; v < column.size(); ++v)
    if (column[v] >= 0 && on_boundary[v]) system.add_diagonal(static_cast<int>(v), 1.0);
  for (size_t e = 0; e < w.size(); ++e) {
    const auto [a, b] = topology.edge_vertices[e];
    if (on_boundary[a] && on_boundary[b]) continue;
    if (!on_boundary[a] && !on_boundary[b]) system.add_edge(static_cast<int>(e), w[e]);
    else system.add_diagonal(on_boundary[a] ? b : a, w[e]);
  }
  system.forget_factorization();
  return system.factorize() == 0;
}

// The interior of uv for its boundary, with the factorization of factorize_interior (same `w`).
bool solve_interior(const EdgeTopology& topology, const std::vector<char>& on_boundary, const std::vector<double>& w,
                    const LaplacianSystem& system, std::vector<Eigen::Vector2d>& uv) {
  const int n = static_cast<int>(uv.size());
  const std::vector<int>& column = system.column();
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(system.size(), 2);
  for (int v = 0; v < n; ++v)
    if (column[v] >= 0 && on_boundary[v]) rhs.row(column[v]) = uv[v].transpose();
  for (size_t e = 0; e < w.size(); ++e) {
    const auto [a, b] = topology.edge_vertices[e];
    if (on_boundary[a] == on_boundary[b]) continue;
    const int inner = on_boundary[a] ? b : a, outer = on_boundary[a] ? a : b;
    rhs.row(column[inner]) += w[e] * uv[outer].transpose();
  }
  const Eigen::MatrixXd x = system.solve(rhs);
  if (!x.allFinite()) return false;
  for (int v = 0; v < n; ++v)
    if (column[v] >= 0 && !on_boundary[v]) uv[v] = x.row(column[v]).transpose();
  return true;
}

// Mean-value interior from the metric `lengths` (per edge). In the flat CETM metric these weights
// reproduce its layout exactly, so they keep the conformal map where cotan weights fold.
void mean_value_interior(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<double>& lengths,
                         const std::vector<char>& on_boundary, std::vector<Eigen::Vector2d>& uv) {
  solve_mean_value_interior(mesh, metric_face_lengths(topology, lengths), on_boundary, uv,
                            "disk map: mean-value system");
}

// Moebius normalisation: repeatedly z -> (z - c) / (1 - conj(c) z), c the area-weighted centre of
// the current image, a fixed-point iteration that is the usual cheap stand-in for the conformal
// barycentre (Douady-Earle). Returns |a| of the composed map's preimage of 0 and the final offset.
std::pair<double, double> centre_by_moebius(std::vector<Eigen::Vector2d>& uv, const std::vector<double>& weight,
                                            const std::vector<char>& on_boundary) {
  double total = 0;
  for (double w : weight) total += w;
  auto centre = [&] {
    Complex c = 0;
    for (size_t v = 0; v < uv.size(); ++v) c += weight[v] * Complex(uv[v].x(), uv[v].y());
    return c / total;
  };
  std::vector<Complex> applied;
  Complex c = centre();
  for (int step = 0; step < kMaxCentringSteps && std::abs(c) > kCentringTolerance; ++step) {
    if (!(std::abs(c) < 0.999)) break;  // would crush the image: keep what we have
    for (size_t v = 0; v < uv.size(); ++v) {
      const Complex z(uv[v].x(), uv[v].y());
      Complex w = (z - c) / (1.0 - std::conj(c) * z);
      if (on_boundary[v]) w /= std::abs(w);
      uv[v] = {w.real(), w.imag()};
    }
    applied.push_back(c);
    c = centre();
  }
  Complex a = 0;  // preimage of 0: invert the steps in reverse order
  for (auto it = applied.rbegin(); it != applied.rend(); ++it) a = (a + *it) / (1.0 + std::conj(*it) * a);
  return {std::abs(a), std::abs(c)};
}

// `image` = G(kappa) minus its change along the two infinitesimal Moebius maps of the disk, which
// move the boundary density by kappa_i cos theta_i and kappa_i sin theta_i (theta_i = the angle of
// vertex i on the circle). The discrete re-set is not exactly Moebius-invariant: it drifts along
// them by ~1e-4 of the mean per round without converging, which stalled the curvature change at
// the drift (and the rounds at their cap). The centring picks the Moebius map anyway. The
// correction has zero sum, so the curvatures keep their total 2pi.
std::vector<double> without_moebius_drift(const std::vector<double>& kappa, const std::vector<double>& image) {
  const Eigen::Index nb = static_cast<Eigen::Index>(kappa.size());
  Eigen::MatrixXd modes(nb, 2);
  Eigen::VectorXd change(nb);
  double theta = 0;
  for (Eigen::Index i = 0; i < nb; ++i) {
    modes(i, 0) = image[i] * std::cos(theta);
    modes(i, 1) = image[i] * std::sin(theta);
    theta += 0.5 * (image[i] + image[(i + 1) % nb]);
    change[i] = image[i] - kappa[i];
  }
  modes.rowwise() -= modes.colwise().mean();
  const Eigen::VectorXd coefficients = modes.colPivHouseholderQr().solve(change);
  if (!coefficients.allFinite()) return image;
  std::vector<double> out(image);
  for (Eigen::Index i = 0; i < nb; ++i) out[i] -= modes.row(i).dot(coefficients);
  return out;
}

// Newton solves with the boundary curvature re-set from each solution (from `metric` first) until
// it changes by at most options.curvature_tolerance; `u` warm-starts and returns the last solution.
// Only the last solve needs the full angle tolerance: the others feed the next curvature, which
// needs them only to a fraction of its current change (Newton then stops after ~1 step). With
// `may_split`, returns early once the curvature has nearly settled while a triangle is flat: the
// caller splits it and comes back, so converging on this mesh would be wasted.
CetmResult solve_curvature_rounds(const TriMesh& mesh, const EdgeTopology& topology,
                                  const std::vector<double>& lengths0, const std::vector<int>& loop,
                                  const std::vector<int>& boundary_edge, const std::vector<double>& metric,
                                  bool may_split, LaplacianSystem& system, std::vector<double>& u,
                                  const DiskMapOptions& options, const ProgressSink& progress,
                                  const std::stop_token& stop, DiskMapReport& report) {
  CetmOptions cetm_options;
  cetm_options.max_iterations = options.max_iterations;
  std::vector<double> kappa = boundary_curvature(boundary_edge, metric);
  std::vector<double> target(mesh.num_vertices(), kTwoPi);
  const double mean_kappa = kTwoPi / static_cast<double>(loop.size());
  CurvatureAccelerator accelerator(kAndersonMemory);
  CetmResult cetm;
  double change = 1.0, previous_change = 0.0;
  bool full = false;  // this round is solved to the full angle tolerance
  for (int round = 0; round < options.max_curvature_rounds; ++round) {
    full = full || round + 1 == options.max_curvature_rounds;
    for (size_t i = 0; i < loop.size(); ++i) target[loop[i]] = std::numbers::pi - kappa[i];
    cetm_options.angle_tolerance =
        full ? options.angle_tolerance : std::max(options.angle_tolerance, kRoundTolerance * change * mean_kappa);
    cetm = solve_cetm(mesh, topology, lengths0, target, u, system, cetm_options, progress, stop);
    report.iterations += cetm.iterations;
    ++report.curvature_rounds;
    if (!cetm.converged) break;
    u = cetm.u;
    const std::vector<double> next = without_moebius_drift(kappa, boundary_curvature(boundary_edge, cetm.lengths));
    previous_change = change;
    change = 0;
    for (size_t i = 0; i < kappa.size(); ++i) change = std::max(change, std::abs(next[i] - kappa[i]));
    change /= mean_kappa;
    report.curvature_change = change;
    if (full && (change <= options.curvature_tolerance || round + 1 == options.max_curvature_rounds)) break;
    // A degenerate triangle (triangle inequality broken: Newton is slow there) is split at once;
    // on a mesh that may not be split any more, it means the Floater fallback, so stop.
    if (cetm.degenerate_faces > 0 && (may_split || change <= kSplitChange)) break;
    if (may_split && change <= kSplitChange && !cetm.flat_corners.empty()) break;
    if (change <= options.curvature_tolerance) {
      kappa = next;  // the loose solve's kappa has settled: solve it fully
      full = true;
      continue;
    }
    kappa = accelerator.next(kappa, next);
    // Solve fully already when the next change is predicted (by the last contraction) to be small
    // enough: that saves the extra full round.
    full = round > 0 && change < previous_change &&
           kPredictionMargin * change * change / previous_change <= options.curvature_tolerance;
  }
  return cetm;
}

// The layout of the flat metric `lengths` scaled to the unit disk's area about its boundary's
// centroid, the boundary projected radially onto the circle and, with `centre`, Moebius-centred.
// Returns why not when the boundary is not a counter-clockwise polygon star-shaped about its
// centroid (empty on success).
std::string layout_on_circle(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<double>& lengths,
                             const std::vector<int>& loop, const std::vector<char>& on_boundary, bool centre,
                             std::vector<Eigen::Vector2d>& uv, DiskMapReport& report) {
  uv = layout_from_lengths(mesh, topology, lengths);
  double area = 0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < loop.size(); ++i) {
    const Eigen::Vector2d &p = uv[loop[i]], &q = uv[loop[(i + 1) % loop.size()]];
    const double cross = p.x() * q.y() - p.y() * q.x();
    area += 0.5 * cross;
    centroid += cross * (p + q) / 6.0;
  }
  if (!(area > 0)) return "layout: the boundary polygon is not counter-clockwise";
  centroid /= area;
  const double radius = std::sqrt(area / std::numbers::pi);
  for (auto& p : uv) p = (p - centroid) / radius;
  const std::vector<double> phi = increasing_angles(uv, loop);
  if (phi.empty()) return "layout: the boundary is not star-shaped about its centroid";
  for (size_t i = 0; i < loop.size(); ++i) uv[loop[i]] = {std::cos(phi[i]), std::sin(phi[i])};
  if (centre) {
    const auto [shift, offset] = centre_by_moebius(uv, vertex_areas(mesh), on_boundary);
    report.mobius_shift = shift;
    report.centre_offset = offset;
  }
  return {};
}

std::string inverted_message(const std::vector<int>& bad) {
  return std::to_string(bad.size()) + " inverted or flat triangle(s) (first: face " + std::to_string(bad.front()) + ")";
}

}  // namespace

DiskMap map_to_disk(const TriMesh& input, const DiskMapOptions& options, const ProgressSink& progress,
                    std::stop_token stop) {
  const Timer timer;
  const SerialCholmod serial_cholmod;
  DiskMap out;
  DiskMapReport& report = out.report;
  out.num_input_vertices = input.num_vertices();
  if (boundary_loop(input).empty())
    throw InputError("boundary-loops", "the mesh has no boundary (a disk has one boundary loop)");

  out.mesh = input;
  TriMesh& mesh = out.mesh;
  std::vector<double> u0;  // warm start per vertex (empty: zero)
  auto apply_splits = [&](const std::vector<EdgeSplit>& splits) {
    std::vector<double> weights;
    const auto parents = split_edges(mesh, splits, &weights);
    for (size_t k = 0; k < parents.size(); ++k) {
      out.added_vertex_parents.push_back(parents[k]);
      out.added_vertex_weights.push_back(weights[k]);
      if (!u0.empty()) u0.push_back((1 - weights[k]) * u0[parents[k][0]] + weights[k] * u0[parents[k][1]]);
    }
    return static_cast<int>(parents.size());
  };
  report.split_ears += apply_splits(ear_splits(mesh, boundary_loop(mesh)));

  double surface_area = 0;
  for (const auto& t : mesh.faces)
    surface_area += 0.5 * (mesh.positions[t[1]] - mesh.positions[t[0]]).cross(mesh.positions[t[2]] - mesh.positions[t[0]]).norm();
  const double scale = 1.0 / std::sqrt(surface_area);

  EdgeTopology topology;
  std::vector<int> loop, boundary_edge;
  std::vector<char> on_boundary;
  std::vector<double> lengths0;
  auto rebuild = [&] {
    topology = build_edge_topology(mesh);
    loop = boundary_loop(mesh);
    boundary_edge = loop_edges(topology, loop, mesh.num_vertices());
    on_boundary.assign(mesh.num_vertices(), 0);
    for (int v : loop) on_boundary[v] = 1;
    lengths0 = scaled_lengths(mesh, topology, scale);
  };
  rebuild();

  std::vector<Eigen::Vector2d> uv;
  bool mapped = false;
  // One system per mesh: the curvature rounds reuse its analysis, its last factorization
  // preconditions the next round's first steps (the warm start keeps the Hessian close), and the
  // harmonic interior re-solve reuses the analysis once more.
  std::unique_ptr<LaplacianSystem> system;
  if (options.force_fallback) {
    report.fallback_reason = "fallback forced by the options";
  } else {
    CetmResult cetm;
    std::vector<double> metric = lengths0;  // lengths the curvature is measured in
    for (int flat_round = 0;; ++flat_round) {
      if (!system || static_cast<int>(system->column().size()) != mesh.num_vertices()) {
        // After splits: the appended vertices take the last columns, so the old ordering serves.
        // (Preconditioning the re-solve by the old factor with the changed rows corrected,
        // borrow_factorization, saved the factorization but cost more PCG iterations: that factor
        // is of u = 0, and aphrodite_sub_221k's later rounds took 9-13 instead of 2-5 per step.)
        // Its factor memory passes on too: fresh memory cost a page fault per page.
        std::vector<int> ordering;
        if (system) ordering = extended_ordering(*system, loop.front(), mesh.num_vertices());
        std::unique_ptr<LaplacianSystem> refined = make_cetm_system(mesh, topology, loop.front(), std::move(ordering));
        if (system) refined->take_factor_memory(*system);
        system = std::move(refined);
      }
      cetm = solve_curvature_rounds(mesh, topology, lengths0, loop, boundary_edge, metric,
                                    flat_round < kMaxFlatRounds, *system, u0, options, progress, stop, report);
      if (!cetm.converged || cetm.flat_corners.empty() || flat_round >= kMaxFlatRounds) break;
      report.split_flat += apply_splits(flat_corner_splits(mesh, topology, cetm.flat_corners, cetm.lengths));
      report.split_ears += apply_splits(ear_splits(mesh, boundary_loop(mesh)));
      rebuild();
      metric = lengths0;
      // The warm start's metric: curvature from it, not from the input lengths.
      for (size_t e = 0; e < metric.size(); ++e) {
        const auto [a, b] = topology.edge_vertices[e];
        metric[e] = lengths0[e] * std::exp(0.5 * (u0[a] + u0[b]));
      }
    }
    report.max_angle_error = cetm.max_angle_error;
    if (!cetm.converged) {
      report.fallback_reason = "Newton: " + cetm.failure;
    } else if (cetm.degenerate_faces > 0) {
      report.fallback_reason = "Newton: " + std::to_string(cetm.degenerate_faces) + " triangle(s) degenerate in the flat metric";
    } else {
      // The harmonic re-solve's matrix depends on the flat metric only: it is assembled and
      // factorized on the second core while the layout is made and centred (CHOLMOD runs serially).
      std::vector<double> w;
      std::future<bool> factorized = std::async(std::launch::async, [&] {
        const SerialCholmod serial_here;  // OpenMP's setting is per thread
        w = cotan_weights(mesh, topology, cetm.lengths);
        return factorize_interior(topology, on_boundary, w, *system);
      });
      try {
        report.fallback_reason = layout_on_circle(mesh, topology, cetm.lengths, loop, on_boundary, options.centre, uv, report);
        throw_if_stopped(stop);
      } catch (...) {
        factorized.wait();
        throw;
      }
      const bool interior_factorized = factorized.get();
      if (report.fallback_reason.empty()) {
        // Interior as the harmonic map of the flat metric: it reproduces the layout where the
        // boundary did not move, and follows the small boundary projection smoothly.
        std::vector<Eigen::Vector2d> harmonic = uv;
        if (interior_factorized && solve_interior(topology, on_boundary, w, *system, harmonic) &&
            non_positive_faces(mesh.faces, harmonic).empty()) {
          uv = std::move(harmonic);
          report.path = "cetm-newton";
          mapped = true;
        } else {
          mean_value_interior(mesh, topology, cetm.lengths, on_boundary, uv);
          if (const auto bad = non_positive_faces(mesh.faces, uv); bad.empty()) {
            report.path = "cetm-newton+mean-value";
            mapped = true;
          } else {
            report.fallback_reason = "mean-value interior: " + inverted_message(bad);
          }
        }
      }
    }
  }

  if (!mapped) {
    throw_if_stopped(stop);
    report.path = "floater";
    report.max_angle_error = 0;
    uv.assign(mesh.num_vertices(), Eigen::Vector2d::Zero());
    std::vector<double> arc(loop.size() + 1, 0.0);
    for (size_t i = 0; i < loop.size(); ++i) arc[i + 1] = arc[i] + lengths0[boundary_edge[i]];
    for (size_t i = 0; i < loop.size(); ++i) {
      const double phi = kTwoPi * arc[i] / arc.back();
      uv[loop[i]] = {std::cos(phi), std::sin(phi)};
    }
    mean_value_interior(mesh, topology, lengths0, on_boundary, uv);
    if (options.centre) {
      const auto [shift, offset] = centre_by_moebius(uv, vertex_areas(mesh), on_boundary);
      report.mobius_shift = shift;
      report.centre_offset = offset;
      // The Moebius map keeps the image bijective in exact arithmetic; re-solve the interior so
      // rounding cannot fold a sliver, with the moved boundary.
      mean_value_interior(mesh, topology, lengths0, on_boundary, uv);
    }
    if (const auto bad = non_positive_faces(mesh.faces, uv); !bad.empty())
      throw SolverError("conformal", "disk map: Floater fallback: " + inverted_message(bad));
  }

  out.uv = std::move(uv);
  out.boundary = loop;
  report.inverted_triangles = 0;
  fill_distortion(mesh, out.uv, report);
  report.seconds = timer.seconds();
  return out;
}

}  // namespace otquad
