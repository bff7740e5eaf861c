#include "core/conformal/rectangle_map.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <tbb/parallel_invoke.h>
#include <tbb/task_group.h>

#include "core/common/errors.h"
#include "core/common/serial_cholmod.h"
#include "core/common/timer.h"
#include "core/conformal/cetm_newton.h"
#include "core/conformal/corner_choice.h"
#include "core/conformal/disk_sides.h"
#include "core/conformal/distortion.h"
#include "core/conformal/harmonic_fallback.h"
#include "core/conformal/layout.h"
#include "core/conformal/refine.h"
#include "core/conformal/triangle_metric.h"
#include "core/mesh/parameterization_check.h"
#include "core/mesh/topology.h"

namespace otquad {

namespace {

using namespace conformal_detail;

constexpr int kMaxFlatRounds = 2;  // refinement rounds for triangles flat in the conformal metric

// Max |target - angle sum| of the planar image (used for the fallback paths).
double planar_angle_error(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv,
                          const std::vector<double>& target) {
  std::vector<double> sum(mesh.num_vertices(), 0.0);
  for (const auto& t : mesh.faces) {
    std::array<double, 3> l;
    for (int k = 0; k < 3; ++k) l[k] = (uv[t[(k + 1) % 3]] - uv[t[(k + 2) % 3]]).norm();
    const auto a = triangle_angles(l);
    for (int k = 0; k < 3; ++k) sum[t[k]] += a.angle[k];
  }
  double err = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v) err = std::max(err, std::abs(target[v] - sum[v]));
  return err;
}

void fill_distortion(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv, ConformalReport& report) {
  const MapDistortion d = measure_distortion(mesh, uv);
  report.quasi_conformal = d.quasi_conformal;
  report.log_area_ratio = d.log_area_ratio;
}

double total_area(const TriMesh& mesh) {
  const std::vector<double> areas = face_areas(mesh);
  return std::accumulate(areas.begin(), areas.end(), 0.0);
}


// Whether the edge opposite some (face, corner) of `flat_corners` is on the boundary.
bool splits_boundary_edge(const EdgeTopology& topology, const std::vector<std::array<int, 2>>& flat_corners) {
  return std::any_of(flat_corners.begin(), flat_corners.end(), [&](const std::array<int, 2>& fc) {
    return topology.edge_faces[topology.face_edges[fc[0]][fc[1]]][1] < 0;
  });
}

std::string inverted_message(const std::vector<int>& bad) {
  return std::to_string(bad.size()) + " inverted or flat triangle(s) in the layout (first: face " +
         std::to_string(bad.front()) + ")";
}

}  // namespace

RectangleMap map_to_rectangle(const TriMesh& input, const ConformalOptions& options, const ProgressSink& progress,
                              std::stop_token stop) {
  const Timer timer;
  const SerialCholmod serial_cholmod;
  RectangleMap out;
  ConformalReport& report = out.report;
  out.num_input_vertices = input.num_vertices();

  std::vector<int> loop;
  EdgeTopology topology;
  // Both walk the whole mesh, serially, before anything else can start.
  tbb::parallel_invoke([&] { loop = boundary_loop(input); }, [&] { topology = build_edge_topology(input); });
  if (loop.empty()) throw InputError("boundary-loops", "the mesh has no boundary (a disk has one boundary loop)");
  const int fixed_vertex = loop[0];
  std::unique_ptr<LaplacianSystem> system;
  std::array<int, 4> corners;
  report.corner_scale = options.corner_scale > 0 ? options.corner_scale : default_corner_scale(input);
  if (options.corners) {
    system = make_cetm_system(input, topology, fixed_vertex);
    corners = *options.corners;
    report.corner_method = "user";
  } else {
    // Newton's first Hessian does not depend on the corners, so it is factorized on the second
    // core while the corner choice factorizes its own harmonic-measure Laplacian (CHOLMOD runs
    // serially; each takes ~0.6 s on aphrodite_sub_221k). Measured at load ~1, map wall s, serial
    // -> overlapped: aphrodite_sub_221k 6.20-6.29 -> 5.31-5.61, face_modelled_sub_103k 1.08-1.10
    // -> 0.84-1.03; the cost is a second factor's memory (face_modelled_sub_103k peak 140 -> 203
    // MB). When ears or chords get split before Newton, the factor still preconditions the refined
    // system (borrow_factorization below). The two systems share one pattern, so its minimum
    // degree ordering (~0.25 s of each analysis) is computed only once, and Newton's system is
    // built and its Hessian assembled on the second core meanwhile (0.36 s on aphrodite_sub_221k,
    // which sat between the ordering and the factorization on the critical path before).
    tbb::task_group group;
    auto wait_and_rethrow = [&] {
      group.wait();
      throw;
    };
    group.run([&] {
      system = make_cetm_system(input, topology, fixed_vertex);
      const std::vector<double> lengths0 = scaled_lengths(input, topology, 1.0 / std::sqrt(total_area(input)));
      assemble_initial_hessian(input, topology, lengths0, *system);
    });
    std::unique_ptr<LaplacianSystem> corner_system;
    try {
      corner_system = make_cetm_system(input, topology, fixed_vertex);
      corner_system->analyse_pattern();
    } catch (...) {
      wait_and_rethrow();
    }
    group.wait();
    system->use_ordering(corner_system->ordering());
    group.run([&] {
      const SerialCholmod serial_here;  // OpenMP's setting is per thread, and this may be another
      system->factorize();
    });
    try {
      // The corner choice's passes over the mesh (boundary curve, centre, the Dirichlet values)
      // once Newton's factorization is under way rather than before it starts: that side also
      // makes its symbolic analysis (aphrodite_sub_221k, load 2.6: 0.74 s, against 0.09 s of
      // passes plus 0.69 s for the corner factorization and solve).
      CornerChoice corner_choice(input, topology, *corner_system, report.corner_scale);
      corners = corner_choice.choose(&report.corner_method);
    } catch (...) {
      wait_and_rethrow();
    }
    group.wait();
    report.factorizations = 1;
  }
  report.seconds_corners = timer.seconds();
  DiskSides sides = make_disk_sides(input.num_vertices(), loop, corners);
  report.corner_angles_deg = corner_angles_deg(input, corners, report.corner_scale);
  throw_if_stopped(stop);

  out.mesh = input;
  TriMesh& mesh = out.mesh;
  std::vector<double> u0;  // warm start of the Newton re-solves, per vertex (empty: zero)
  auto record_added = [&](const std::vector<std::array<int, 2>>& parents, const std::vector<double>& weights) {
    for (size_t k = 0; k < parents.size(); ++k) {
      out.added_vertex_parents.push_back(parents[k]);
      out.added_vertex_weights.push_back(weights[k]);
      if (!u0.empty()) u0.push_back((1 - weights[k]) * u0[parents[k][0]] + weights[k] * u0[parents[k][1]]);
    }
  };
  auto split_elements = [&] {
    RefineResult refined = split_ears_and_chords(mesh, sides);
    report.split_ears += refined.split_ears;
    report.split_chords += refined.split_chords;
    record_added(refined.added_vertex_parents, std::vector<double>(refined.added_vertex_parents.size(), 0.5));
  };
  split_elements();

  const double surface_area = total_area(mesh);  // splits do not change it
  std::vector<double> target;
  // `faces_before`: the faces `topology` is of.
  auto rebuild = [&](const std::vector<std::array<int, 3>>& faces_before) {
    if (mesh.faces != faces_before) topology = refreshed_topology(topology, faces_before, mesh);
    target.assign(mesh.num_vertices(), 2.0 * std::numbers::pi);
    for (int v = 0; v < mesh.num_vertices(); ++v)
      if (sides.is_corner(v)) target[v] = 0.5 * std::numbers::pi;
      else if (sides.is_boundary(v)) target[v] = std::numbers::pi;
  };
  rebuild(input.faces);

  std::vector<Eigen::Vector2d> uv;
  RectangleFit fit;
  bool mapped = false;
  if (options.force_fallback) {
    report.fallback_reason = "fallback forced by the options";
  } else {
    // Unit total area keeps the Hessian and the angle tolerance independent of the mesh's units.
    const double scale = 1.0 / std::sqrt(surface_area);
    CetmOptions cetm_options;
    cetm_options.angle_tolerance = options.angle_tolerance;
    cetm_options.max_iterations = options.max_iterations;
    CetmResult cetm;
    const Timer newton_timer;
    for (int round = 0;; ++round) {
      const std::vector<double> lengths0 = scaled_lengths(mesh, topology, scale);
      // Refinement changes the pattern. The re-solve is preconditioned by the old factor with the
      // changed rows corrected exactly (borrow_factorization), which saves a factorization.
      // (Extending the old factor by the diagonal only was tried: the split triangles' large
      // cotangents cost ~10 extra PCG iterations per step, more than a new factorization.)
      if (static_cast<int>(system->column().size()) != mesh.num_vertices()) {
        // Added vertices take the last columns; eliminating them last keeps the old ordering good.
        std::unique_ptr<LaplacianSystem> refined = make_cetm_system(
            mesh, topology, fixed_vertex, extended_ordering(*system, fixed_vertex, mesh.num_vertices()));
        refined->borrow_factorization(system);
        system = std::move(refined);
      }
      cetm_options.stop_at_flat = round < kMaxFlatRounds;
      cetm = solve_cetm(mesh, topology, lengths0, target, u0, *system, cetm_options, progress, stop);
      report.iterations += cetm.iterations;
      for (NewtonStep step : cetm.trace) {
        step.round = round;
        report.factorizations += step.refactorized;
        report.newton_trace.push_back(step);
      }
      if (!(cetm.converged || cetm.stopped_at_flat) || cetm.flat_corners.empty() || round >= kMaxFlatRounds) break;
      // A triangle (nearly) flat in the conformal metric cannot be laid out: split it, then re-solve
      // from the old u.
      const std::vector<EdgeSplit> splits = flat_corner_splits(mesh, topology, cetm.flat_corners, cetm.lengths);
      const bool boundary_split = splits_boundary_edge(topology, cetm.flat_corners);
      u0 = cetm.u;
      std::vector<double> weights;
      const std::vector<std::array<int, 3>> faces_before = mesh.faces;
      const auto parents = split_edges(mesh, splits, &weights);
      report.split_flat += static_cast<int>(parents.size());
      record_added(parents, weights);
      if (boundary_split) {
        sides = make_disk_sides(mesh.num_vertices(), boundary_loop(mesh), corners);
        split_elements();
      } else {
        // Interior vertices only: the boundary and its sides stay, and no ear or chord can appear
        // (every new edge has the new interior vertex at one end), so the boundary walk and the
        // ear and chord scan are skipped.
        extend_roles(sides, mesh.num_vertices());
      }
      rebuild(faces_before);
    }
    report.seconds_newton = newton_timer.seconds();
    const Timer layout_timer;
    report.max_angle_error = cetm.max_angle_error;
    if (!cetm.converged) {
      report.fallback_reason = "Newton: " + cetm.failure;
    } else if (cetm.degenerate_faces > 0) {
      const std::string degenerate =
          "Newton: " + std::to_string(cetm.degenerate_faces) + " triangle(s) degenerate in the flat metric";
      uv = metric_floater_rectangle(mesh, topology, sides.sides, cetm.lengths);
      fit = fit_rectangle(uv, sides, surface_area);
      if (!fit.ok) {
        report.fallback_reason = degenerate + ", and its mean-value layout: " + fit.failure;
      } else if (const auto bad = non_positive_faces(mesh.faces, uv); !bad.empty()) {
        report.fallback_reason = degenerate + ", and its mean-value layout: " + inverted_message(bad);
      } else {
        mapped = true;
        report.path = "cetm-newton+mean-value";
        const auto [lo, hi] = std::minmax_element(cetm.u.begin(), cetm.u.end());
        report.log_scale_spread = *hi - *lo;
      }
    } else {
      uv = layout_from_lengths(mesh, topology, cetm.lengths);
      fit = fit_rectangle(uv, sides, surface_area);
      if (!fit.ok) {
        report.fallback_reason = "layout: " + fit.failure;
      } else if (const auto bad = non_positive_faces(mesh.faces, uv); !bad.empty()) {
        report.fallback_reason = "layout: " + inverted_message(bad);
      } else {
        mapped = true;
        report.path = "cetm-newton";
        const auto [lo, hi] = std::minmax_element(cetm.u.begin(), cetm.u.end());
        report.log_scale_spread = *hi - *lo;
      }
    }
    report.seconds_layout = layout_timer.seconds();
  }

  if (!mapped) {
    throw_if_stopped(stop);
    report.path = "harmonic";
    uv = mixed_harmonic_rectangle(mesh, topology, sides);
    fit = fit_rectangle(uv, sides, surface_area);
    std::vector<int> bad = fit.ok ? non_positive_faces(mesh.faces, uv) : std::vector<int>{};
    if (!fit.ok || !bad.empty()) {
      throw_if_stopped(stop);
      report.path = "harmonic+floater";
      floater_interior(mesh, topology, sides, uv);
      fit = fit_rectangle(uv, sides, surface_area);
      if (!fit.ok) throw SolverError("conformal", "Floater fallback: " + fit.failure);
      bad = non_positive_faces(mesh.faces, uv);
      if (!bad.empty()) throw SolverError("conformal", "Floater fallback: " + inverted_message(bad));
    }
    report.max_angle_error = planar_angle_error(mesh, uv, target);
    report.log_scale_spread = area_scale_spread(mesh, uv);
  }

  out.uv = std::move(uv);
  out.width = report.width = fit.width;
  out.height = report.height = fit.height;
  report.modulus = fit.width / fit.height;
  out.corners = report.corners = corners;
  out.sides = sides.sides;
  report.inverted_triangles = 0;
  fill_distortion(mesh, out.uv, report);
  report.seconds = timer.seconds();
  return out;
}

}  // namespace otquad
