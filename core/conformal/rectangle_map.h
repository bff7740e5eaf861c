#pragma once
// Conformal map of a topological disk onto a planar rectangle with four boundary corners
// (discrete Ricci flow for extremal length: Newton on the convex vertex-scaling energy of
// Springborn-Schroeder-Pinkall 2008, target angle sums 2pi inside, pi on the sides, pi/2 at the
// corners), with an automatic fallback that always gives a bijective map.
#include <array>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/common/progress.h"
#include "core/common/stats.h"
#include "core/conformal/newton_trace.h"
#include "core/mesh/tri_mesh.h"

namespace otquad {

struct ConformalOptions {
  std::optional<std::array<int, 4>> corners;  // boundary vertex ids in loop order; automatic if empty
  double angle_tolerance = 1e-10;             // stop at max |target - angle sum| below this (radians)
  int max_iterations = 60;                    // Newton iterations before falling back
  bool force_fallback = false;                // skip Newton (tests of the fallback path)
  // Mesh units: the quad edge length the automatic corners are judged at and the report's corner
  // angles are measured at; 0 = default_corner_scale(mesh) (one edge of a 4000-quad grid).
  double corner_scale = 0;
};

struct ConformalReport {
  std::string path;             // "cetm-newton", "cetm-newton+mean-value" (Newton converged but left
                                // triangles degenerate in the flat metric: the interior by its
                                // mean-value weights), "harmonic" or "harmonic+floater"
  std::string fallback_reason;  // why Newton was abandoned (empty when it succeeded)
  std::string corner_method;    // "user" or how the automatic choice was made
  std::array<int, 4> corners{};
  // boundary_corner_angle_deg at each corner over `corner_scale` (mesh units): about the angle the
  // corner quad of a grid with that edge length makes there (> 180: reflex, an inverted quad).
  std::array<double, 4> corner_angles_deg{};
  double corner_scale = 0;
  double width = 0, height = 0, modulus = 0;  // modulus = width / height
  int iterations = 0;
  double max_angle_error = 0;      // radians, of the metric the layout used
  Summary quasi_conformal;         // per triangle, ratio of singular values of the affine map (>= 1)
  Summary log_area_ratio;          // per triangle, log(param area / surface area), areas normalised
  double log_scale_spread = 0;     // max u - min u of the conformal factors
  int split_ears = 0, split_chords = 0;  // edges split before mapping
  int split_flat = 0;                    // edges split because a triangle became flat in the metric
  int inverted_triangles = 0;      // after the final layout, checked exactly (0 on success)
  double seconds = 0;
  // Where the time went (wall): corner choice (with the first Hessian factorised alongside), the
  // Newton rounds with their splits, and the layout with the rectangle fit.
  double seconds_corners = 0, seconds_newton = 0, seconds_layout = 0;
  int factorizations = 0;  // of Newton's Hessian, the first included (not the corner choice's Laplacian)
  std::vector<NewtonStep> newton_trace;  // every Newton iteration of every round
};

struct RectangleMap {
  // The input mesh, refined where needed (ears and same-side chords are split at edge midpoints;
  // edges opposite an angle that becomes flat in the conformal metric are split where the flat
  // corner projects onto them): input vertices keep their ids; added vertex num_input_vertices + k
  // lies at (1 - t) a + t b with (a, b) = added_vertex_parents[k], t = added_vertex_weights[k]
  // (0.5 for midpoints). A split face keeps its index for one half; the other halves are appended.
  TriMesh mesh;
  int num_input_vertices = 0;
  std::vector<std::array<int, 2>> added_vertex_parents;
  std::vector<double> added_vertex_weights;
  // Per vertex of `mesh`, inside [0, width] x [0, height]; scaled so width x height equals the
  // surface area (uv in the mesh's length units).
  std::vector<Eigen::Vector2d> uv;
  double width = 0, height = 0;
  std::array<int, 4> corners{};     // corners[k] maps to (0,0), (W,0), (W,H), (0,H) for k = 0..3
  std::array<std::vector<int>, 4> sides;  // side k: corners[k] .. corners[k+1], inclusive, in order
  ConformalReport report;
};

// Interior angle of the surface's boundary at boundary vertex `vertex`, in degrees (0, 360): the
// angle between the chords to the boundary points `arc` mesh units before and after it along the
// boundary polyline, measured in the tangent plane (normal averaged over the faces along that
// stretch) on the surface's side. 180 on a straight stretch, > 180 at a concave (reflex) spot.
// A grid of quads with edge ~`arc` pulled back conformally has about this angle at a corner put
// there (the map keeps the angle of the boundary at the quad's scale, not the exact pi/2).
// Throws InputError("invalid-corners") when `vertex` is not on the boundary.
double boundary_corner_angle_deg(const TriMesh& mesh, int vertex, double arc);

// sqrt(surface area / 4000): the edge of a square quad in a 4000-quad grid (the pipeline's default).
double default_corner_scale(const TriMesh& mesh);

// The boundary's clear corners: vertices where the boundary tangent turns by at least 0.8 rad
// (46 degrees) within +-1/40 of the boundary length, pairwise at least 1/8 of it apart. `corners`
// is set (in loop order) when four of them carry at least 60% of the boundary's positive turning:
// a boundary with four clear corners, like a sheet or a square patch; a face scan's boundary turns
// everywhere a little and has none.
struct ClearCorners {
  int clear_turns = 0;
  double turn_share = 0;  // share of the positive turning at the (up to four) strongest clear turns
  std::optional<std::array<int, 4>> corners;
};
ClearCorners find_clear_corners(const TriMesh& mesh);

// Four boundary corners for a disk. On boundaries with sharp turns, the four largest turns that
// are well apart. Otherwise harmonic measure seen from the surface's centre: four points a
// quarter of it apart bound a conformal square (modulus 1); each corner is then moved within a
// window of harmonic measure around its quarter point (and the quarters rotated jointly) to
// where the boundary angle at `corner_scale` (mesh units; 0 = default_corner_scale) is smallest,
// trading the worst corner angle against the modulus (exact from the harmonic measure of the
// four points). `method` says which rule chose them.
std::array<int, 4> choose_rectangle_corners(const TriMesh& mesh, std::string* method = nullptr,
                                            double corner_scale = 0);

// Throws InputError for corners that are not four distinct boundary vertices in loop order, and
// Cancelled when `stop` fires. Never returns a map with an inverted triangle: throws SolverError
// if even the fallback fails.
RectangleMap map_to_rectangle(const TriMesh& mesh, const ConformalOptions& options = {},
                              const ProgressSink& progress = {}, std::stop_token stop = {});

}  // namespace otquad
