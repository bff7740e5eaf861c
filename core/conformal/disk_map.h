#pragma once
// Conformal map of a topological disk onto the unit disk: Newton on the same convex vertex-scaling
// (CETM) energy as the rectangle map, with target angle sums 2pi inside and pi - kappa_i on the
// boundary, where the geodesic curvature kappa_i = 2pi (dual boundary length of i) / (boundary
// length), both in the current metric, is re-set after each solve until it stops changing (the
// flat metric of a round disk has boundary curvature proportional to arc length; the same
// iteration as BFF's disk mode, Sawhney-Crane 2017). The layout is then put exactly on the circle
// (radial projection), Moebius-centred, and its interior re-solved as a harmonic map of the flat
// metric with that boundary, so the result is on the circle and bijective (checked exactly).
// Fallback: Floater's mean-value map with the boundary on the circle by arc length.
#include <array>
#include <stop_token>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/common/progress.h"
#include "core/common/stats.h"
#include "core/mesh/tri_mesh.h"

namespace otquad {

struct DiskMapOptions {
  double angle_tolerance = 1e-10;     // per Newton solve: max |target - angle sum| (radians)
  int max_iterations = 60;            // Newton iterations per solve before falling back
  int max_curvature_rounds = 12;      // re-sets of the boundary curvature
  // Stop re-setting when no kappa_i changes by more than this fraction of the mean 2pi / #boundary
  // (not counting the change along the two infinitesimal Moebius maps, which the centring fixes).
  // The plain re-set converges linearly (error halves per round); it is Anderson-accelerated and
  // its intermediate rounds are solved loosely (~1 warm Newton step each). The radial projection
  // absorbs the remainder, so a loose tolerance costs no quality.
  double curvature_tolerance = 1e-3;
  bool centre = true;                 // Moebius normalisation: area-weighted centre of S near 0
  bool force_fallback = false;        // skip Newton (tests of the fallback path)
};

struct DiskMapReport {
  std::string path;             // "cetm-newton" (interior re-solved by cotan weights of the flat
                                // metric), "cetm-newton+mean-value" (mean-value weights of the
                                // flat metric: cotan folded) or "floater" (fallback)
  std::string fallback_reason;  // why Newton was abandoned (empty when it succeeded)
  int iterations = 0;           // Newton iterations over all solves
  int curvature_rounds = 0;     // Newton solves with re-set boundary curvature
  double curvature_change = 0;  // last max |kappa change| / mean kappa, Moebius drift removed
  double max_angle_error = 0;   // radians, of the last Newton metric (0 on the fallback path)
  double mobius_shift = 0;      // |a| of the centring Moebius map z -> (z - a) / (1 - conj(a) z)
  double centre_offset = 0;     // |area-weighted centre| after centring
  Summary quasi_conformal;      // per triangle, ratio of singular values of the affine map (>= 1)
  Summary log_area_ratio;       // per triangle, log(param area / surface area), areas normalised
  double log_scale_spread = 0;  // max u - min u, u = log(param / surface vertex area) / 2 of the final map
  int split_ears = 0;           // boundary vertices with one triangle: opposite edge split
  int split_flat = 0;           // edges split because a triangle became flat in the metric
  int inverted_triangles = 0;   // after the final map, checked exactly (0 on success)
  double seconds = 0;
};

struct DiskMap {
  // The input mesh, refined where needed (as RectangleMap: input vertices keep their ids; added
  // vertex num_input_vertices + k lies at (1 - t) a + t b, (a, b) = added_vertex_parents[k],
  // t = added_vertex_weights[k]).
  TriMesh mesh;
  int num_input_vertices = 0;
  std::vector<std::array<int, 2>> added_vertex_parents;
  std::vector<double> added_vertex_weights;
  std::vector<Eigen::Vector2d> uv;  // per vertex of `mesh`, in the closed unit disk
  // Boundary vertices of `mesh` in loop order (surface on the left), counter-clockwise on the
  // circle: uv[boundary[i]] has |uv| = 1 (to rounding) and strictly increasing angle.
  std::vector<int> boundary;
  DiskMapReport report;
};

// Throws InputError("boundary-loops") for a mesh without boundary, InputError("too-small") for a
// mesh that is a single triangle, Cancelled when `stop` fires, SolverError if even the fallback
// folds (it cannot on a valid disk). Never returns a map with an inverted triangle.
DiskMap map_to_disk(const TriMesh& mesh, const DiskMapOptions& options = {}, const ProgressSink& progress = {},
                    std::stop_token stop = {});

}  // namespace otquad
