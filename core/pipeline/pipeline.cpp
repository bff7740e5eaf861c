#include "core/pipeline/pipeline.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <sstream>

#include <tbb/task_group.h>

#include "core/common/timer.h"
#include "core/conformal/distortion.h"
#include "core/conformal/harmonic_fallback.h"
#include "core/mesh/boundary_ears.h"
#include "core/mesh/narrow_parts.h"
#include "core/mesh/parameterization_check.h"
#include "core/mesh/topology.h"
#include "core/mesh/validate.h"
#include "core/ot/coincident_points.h"
#include "core/pipeline/boundary_conform.h"
#include "core/pipeline/fidelity.h"
#include "core/pipeline/layout_choice.h"
#include "core/pipeline/quad_equidistribution.h"
#include "core/pipeline/report_warnings.h"
#include "core/quad/ogrid.h"
#include "core/quad/ogrid_pullback.h"
#include "core/quad/param_locator.h"
#include "core/quad/quad_smoothing.h"

namespace otquad {
namespace {

std::string describe_invalid_mesh(const ValidationReport& report) {
  std::ostringstream out;
  out << "the mesh is not a valid topological disk:";
  for (const auto& issue : report.issues)
    if (issue.severity == Severity::error) out << " [" << issue.code << "] " << issue.message << ";";
  return out.str();
}

std::string describe(const std::vector<FieldError>& errors) {
  std::string out;
  for (const auto& e : errors) out += (out.empty() ? "" : "; ") + (e.pointer.empty() ? "/" : e.pointer) + ": " + e.message;
  return out;
}

// The field in the numbering of the refined mesh: vertex-centred bumps become explicit centres,
// vertex_scale follows the compaction, and an added vertex (on an edge of the input) takes the
// factor interpolated along that edge.
// `Map`: RectangleMap or DiskMap (both refine the input the same way).
template <class Map>
DensityField field_on_refined_mesh(const DensityField& field, const PolygonSoup& soup,
                                   const std::vector<int>& input_vertex, const Map& map) {
  DensityField out = field;
  for (auto& bump : out.bumps)
    if (bump.vertex) bump.center = soup.positions[*bump.vertex], bump.vertex.reset();
  if (!field.vertex_scale.empty()) {
    out.vertex_scale.resize(map.mesh.num_vertices());
    for (int i = 0; i < map.num_input_vertices; ++i) out.vertex_scale[i] = field.vertex_scale[input_vertex[i]];
    for (size_t k = 0; k < map.added_vertex_parents.size(); ++k) {
      const auto [a, b] = map.added_vertex_parents[k];
      const double t = map.added_vertex_weights[k];
      out.vertex_scale[map.num_input_vertices + k] = (1 - t) * out.vertex_scale[a] + t * out.vertex_scale[b];
    }
  }
  return out;
}

std::vector<char> boundary_flags(const RectangleMap& map) {
  std::vector<char> flags(map.mesh.num_vertices(), 0);
  for (const auto& side : map.sides)
    for (int v : side) flags[v] = 1;
  return flags;
}

std::array<int, 2> resolution_for(const QuadTarget& target, const Box2& domain) {
  if (target.resolution) return *target.resolution;
  return grid_resolution(target.target_count, domain.width() / domain.height());
}

int requested_quad_count(const QuadTarget& target) {
  return target.resolution ? (*target.resolution)[0] * (*target.resolution)[1] : target.target_count;
}

// The side of a square quad of the requested count's mean area on `mesh`'s surface.
double quad_size(const TriMesh& mesh, const QuadTarget& target) {
  double surface_area = 0;
  for (double a : face_areas(mesh)) surface_area += a;
  return std::sqrt(surface_area / std::max(1, requested_quad_count(target)));
}

// The mesh as a validated TriMesh (input_vertex: its vertex -> the file's), or InputError for a
// mesh that is no disk or a spec that does not fit it.
TriMesh checked_mesh(const PolygonSoup& soup, const PipelineSpec& spec, std::vector<int>& input_vertex) {
  const ValidationReport validation = validate_mesh(soup);
  if (!validation.is_valid_disk()) throw InputError("invalid-mesh", describe_invalid_mesh(validation));
  std::vector<FieldError> spec_errors = check_density_field(spec.density, soup.positions);
  if (spec.corners)
    for (int k = 0; k < 4; ++k)
      if ((*spec.corners)[k] < 0 || (*spec.corners)[k] >= soup.num_vertices())
        spec_errors.push_back({"/corners/" + std::to_string(k), "vertex id out of range"});
  if (!spec_errors.empty()) throw InputError("invalid-spec", describe(spec_errors));
  // A bad solver.ot_points is refused here, before the conformal map, not at the OT stage.
  ot_points_to_solve(spec.ot_points, soup.num_vertices(), requested_quad_count(spec.quads),
                     spec.placement == VertexPlacement::brenier);
  return to_tri_mesh(soup, &input_vertex);
}

struct RectanglePrepared {
  RectangleMap map;               // the refined mesh and its conformal rectangle
  std::vector<int> input_vertex;  // map's input vertices -> the file's (fewer when ears were trimmed)
  std::vector<double> rho;        // per vertex of map.mesh
  OtProblem problem;              // domain = the rectangle scaled by domain_scale
  StageSeconds seconds;           // conformal, density
};

// A vertex of the (refined) mesh in the user's terms: its id in the file, or that refinement added it.
std::string file_vertex_name(const std::vector<int>& input_vertex, int v) {
  return v < static_cast<int>(input_vertex.size()) ? "vertex " + std::to_string(input_vertex[v])
                                                   : std::string("a vertex added by refinement");
}

// The rectangle map of `mesh` with the spec's corners (file ids, renumbered through input_vertex)
// or automatic ones judged at the size of the quads asked for; report.corners in file ids.
RectangleMap map_mesh_to_rectangle(const PolygonSoup& soup, const TriMesh& mesh, const std::vector<int>& input_vertex,
                                   const PipelineSpec& spec, const ProgressSink& progress, std::stop_token stop) {
  ConformalOptions conformal;
  conformal.corner_scale = quad_size(mesh, spec.quads);
  if (spec.corners) {
    std::vector<int> compact(soup.num_vertices(), -1);
    for (int i = 0; i < mesh.num_vertices(); ++i) compact[input_vertex[i]] = i;
    std::array<int, 4> corners{};
    for (int k = 0; k < 4; ++k) {
      corners[k] = compact[(*spec.corners)[k]];
      if (corners[k] < 0)
        throw InputError("invalid-spec", "/corners/" + std::to_string(k) + ": vertex " +
                                             std::to_string((*spec.corners)[k]) + " is not used by any face");
    }
    conformal.corners = corners;
  }
  report_progress(progress, {"conformal", 0, 0});
  RectangleMap map = map_to_rectangle(mesh, conformal, progress, stop);
  for (int k = 0; k < 4; ++k) map.report.corners[k] = input_vertex[map.corners[k]];  // file numbering
  return map;
}

// The OT's source domain: the map's rectangle scaled by domain_scale about its centre.
Box2 ot_rectangle(const RectangleMap& map, double domain_scale) {
  return Box2{Eigen::Vector2d::Zero(), Eigen::Vector2d(map.width, map.height)}.scaled(domain_scale);
}

// Two of `points` (per vertex of `mesh`) closer than `min_distance`, said in the surface's terms:
// where, which file vertices, how far apart; empty when there are none.
std::string describe_squeeze(const TriMesh& mesh, const std::vector<int>& input_vertex,
                             const std::vector<Eigen::Vector2d>& points, double min_distance,
                             const std::string& map_name) {
  const auto pair = find_coincident_points(points, min_distance);
  if (!pair) return {};
  const Eigen::Vector3d& p = mesh.positions[pair->a];
  char text[400];
  std::snprintf(text, sizeof text,
                "the %s map squeezes the surface near (%.6g, %.6g, %.6g) below double precision: %s and %s land "
                "%.3g apart",
                map_name.c_str(), p.x(), p.y(), p.z(), file_vertex_name(input_vertex, pair->a).c_str(),
                file_vertex_name(input_vertex, pair->b).c_str(), pair->distance);
  return text;
}

// Two vertices of the map closer than `margin` x the distance the OT can separate in the
// rectangle scaled by domain_scale (see describe_squeeze).
std::string squeeze_description(const RectangleMap& map, const std::vector<int>& input_vertex, double domain_scale,
                                double margin = 1) {
  return describe_squeeze(map.mesh, input_vertex, map.uv, margin * coincidence_distance(ot_rectangle(map, domain_scale)),
                          map.report.path);
}

// A conformal map squeezes a long thin protrusion exponentially; below double precision two
// vertices land on (nearly) one point and no power diagram can give them their cells. Said here
// in the surface's terms, before the OT fails with no admissible step. Each layout checks its
// final map once: the O-grid before its OT, the rectangle within its fallbacks
// (unsqueeze_rectangle_map), whose first check is this one.
void throw_if_squeezed(const TriMesh& mesh, const std::vector<int>& input_vertex,
                       const std::vector<Eigen::Vector2d>& points, const ConvexDomain& domain) {
  const std::string squeezed = describe_squeeze(mesh, input_vertex, points, coincidence_distance(domain), "conformal");
  if (squeezed.empty()) return;
  const Box2& box = domain.bounds();
  char text[160];
  std::snprintf(text, sizeof text,
                " in a parameter domain %.3g across (a long, thin protrusion there?); trim it or try the other layout",
                std::hypot(box.width(), box.height()));
  throw SolverError("conformal", squeezed + text);
}

void append_reason(ConformalReport& report, const std::string& text) {
  report.fallback_reason = report.fallback_reason.empty() ? text : report.fallback_reason + "; " + text;
}

// The map's uv replaced by the arc-length Floater map of the same refined mesh, which does not
// squeeze along the boundary; its area distortion is what the OT corrects anyway, its angle
// distortion the grid inherits.
void use_arc_length_floater(RectangleMap& map) {
  map.uv = conformal_detail::arc_length_floater_rectangle(map.mesh, map.sides, map.width, map.height);
  ConformalReport& report = map.report;
  report.path = "floater-arclength";
  const conformal_detail::MapDistortion d = conformal_detail::measure_distortion(map.mesh, map.uv);
  report.quasi_conformal = d.quasi_conformal;
  report.log_area_ratio = d.log_area_ratio;
  report.log_scale_spread = conformal_detail::area_scale_spread(map.mesh, map.uv);
  report.max_angle_error = 0;  // no angle target: the map is not conformal
}

// A conformal map squeezes a long, thin protrusion exponentially in its length over its width: on
// a ragged scan boundary two vertices can land closer than double precision separates (1e-14
// apart on ragged crops of cowhead_15k), and no power diagram can give them their cells. The
// strips one triangle wide (chains of boundary ears, all of whose vertices land on one side) are
// trimmed and the mesh mapped again; if that still squeezes, the arc-length Floater map takes
// over. Both said in the report's fallback reason (with the count and area trimmed) and path.
// The spec's corners are never trimmed.
//
// The trimmed mesh's map must keep its vertices this many times further apart than the OT's
// coincidence distance: on the ragged crop of chinese_lion_17k it squeezed less than that but
// enough to stall the OT (max cell-area error 143 after 200 Newton iterations).
constexpr double kTrimmedSqueezeMargin = 1e4;

// When the map itself fails (its fallbacks lay squeezed triangles flat), `failure` says why and
// the trimmed mesh is mapped the same way; `out.map` is then not yet set. When the OT's moved
// conformal map could not be untangled, `tangled` says so, and the (trimmed) mesh gets the
// arc-length Floater map whether or not its conformal map squeezes.
void unsqueeze_rectangle_map(const PolygonSoup& soup, const TriMesh& mesh, const PipelineSpec& spec,
                             const ProgressSink& progress, std::stop_token stop, RectanglePrepared& out,
                             const SolverError* failure = nullptr, const std::string* tangled = nullptr) {
  std::string squeezed = failure   ? std::string("the rectangle map failed (") + failure->what() + ")"
                         : tangled ? *tangled
                                   : squeeze_description(out.map, out.input_vertex, spec.domain_scale);
  if (squeezed.empty()) return;
  std::vector<int> keep;
  if (spec.corners)
    for (int v = 0; v < mesh.num_vertices(); ++v)
      if (std::find(spec.corners->begin(), spec.corners->end(), out.input_vertex[v]) != spec.corners->end())
        keep.push_back(v);
  BoundaryTrim trim = trim_boundary_ears(mesh, keep);
  if (trim.faces_removed > 0) {
    std::vector<int> trimmed_input(trim.old_vertex.size());
    for (size_t v = 0; v < trim.old_vertex.size(); ++v) trimmed_input[v] = out.input_vertex[trim.old_vertex[v]];
    char text[200];
    std::snprintf(text, sizeof text, "so %d triangle(s) in strips one triangle wide along the boundary (%.3g %% of "
                  "the surface area) were trimmed and the rest mapped again", trim.faces_removed,
                  100.0 * trim.area_fraction);
    const std::string before = failure ? std::string() : out.map.report.fallback_reason;
    out.input_vertex = std::move(trimmed_input);
    try {
      out.map = map_mesh_to_rectangle(soup, trim.mesh, out.input_vertex, spec, progress, stop);
    } catch (const SolverError& again) {
      throw SolverError(again.stage(), squeezed + ", " + text + ", which failed too: " + again.what());
    }
    const std::string again = out.map.report.fallback_reason;
    out.map.report.fallback_reason = before;
    append_reason(out.map.report, squeezed + ", " + text);
    if (!again.empty()) append_reason(out.map.report, again);
    if (!tangled) {
      squeezed = squeeze_description(out.map, out.input_vertex, spec.domain_scale, kTrimmedSqueezeMargin);
      if (squeezed.empty()) return;
    }
  } else if (failure) {
    throw *failure;
  }
  append_reason(out.map.report, squeezed + ", so the boundary is placed by arc length and the interior by "
                                           "mean-value weights");
  use_arc_length_floater(out.map);
  throw_if_squeezed(out.map.mesh, out.input_vertex, out.map.uv, ot_rectangle(out.map, spec.domain_scale));
}

// `tangled`: see unsqueeze_rectangle_map.
RectanglePrepared prepare_rectangle_problem(const PolygonSoup& soup, const TriMesh& mesh,
                                            const std::vector<int>& input_vertex, const PipelineSpec& spec,
                                            const ProgressSink& progress, std::stop_token stop,
                                            const std::string* tangled = nullptr) {
  RectanglePrepared out;
  Timer conformal_timer;
  out.input_vertex = input_vertex;
  try {
    out.map = map_mesh_to_rectangle(soup, mesh, input_vertex, spec, progress, stop);
    unsqueeze_rectangle_map(soup, mesh, spec, progress, stop, out, nullptr, tangled);
  } catch (const SolverError& failure) {
    if (failure.stage() != std::string("conformal") || out.input_vertex.size() != input_vertex.size()) throw;
    unsqueeze_rectangle_map(soup, mesh, spec, progress, stop, out, &failure);
  }
  out.seconds.conformal = conformal_timer.seconds();

  Timer density_timer;
  const DensityField field = field_on_refined_mesh(spec.density, soup, out.input_vertex, out.map);
  out.rho = evaluate_density(field, out.map.mesh.positions);
  out.problem.domain = ot_rectangle(out.map, spec.domain_scale);
  out.problem.points = out.map.uv;
  out.problem.masses = target_masses(out.rho, vertex_areas(out.map.mesh), out.problem.domain.area());
  out.seconds.density = density_timer.seconds();
  return out;
}

// What differs between the layouts, behind one shape: the refined mesh with its conformal map and
// OT problem, how a moved parameterisation is made boundary-conforming again, and how the quad
// template is pulled back through it.
struct LayoutStages {
  const TriMesh* mesh = nullptr;
  const std::vector<int>* input_vertex = nullptr;  // checked mesh vertex -> the file's (refinement appends)
  OtProblem problem;
  std::vector<double> rho;
  std::vector<char> on_boundary;
  std::function<void(std::vector<Eigen::Vector2d>&)> snap_boundary;
  BoundarySlide slide_boundary;  // for untangle: a chord point back onto the boundary
  // Through the parameterisation a locator was built on (one locator serves a candidate's
  // pull-back and post-passes, and all candidates through the same map).
  using PullBack = std::function<QuadMesh(const ParamLocator&, PullbackStats*)>;
  PullBack pull_back;
  std::function<NodeConstraints(const QuadMesh&)> smoothing_constraints;
  // Other templates of about the requested size, tried in order when quads stay folded (the
  // template's cells have equal area, so any of them keeps the density promise). Which one was
  // kept, transport_and_pull_back returns (the rectangle's kept mesh also says it by QuadMesh::nx, ny).
  std::vector<PullBack> alternative_pull_backs;
  // Where the boundary vertices crowd along the boundary, spreads them (before the re-embedding of
  // tangles untangling left, boundary_conform.h); empty where the layout has none.
  std::function<void(std::vector<Eigen::Vector2d>&)> spread_boundary;
  // Called once with the parameterisation before its pull-backs: picks the template's orientation
  // where it has one to pick (the O-grid's rotation; empty for the rectangle, tied to its sides),
  // and says whether the rival pull-backs are worth their post-passes.
  std::function<bool(const ParamLocator&)> choose_orientation;
  // Pull-backs that also go through the post-passes (the O-grid's next-ranked turns), beside the
  // first; after the first's retries, one with fewer folds, or as many and fewer quads outside the
  // gates, replaces it, and keep_rival(k) is told so.
  std::vector<PullBack> rival_pull_backs;
  std::function<void(int)> keep_rival;
};

void throw_unless_converged(const OtResult& ot, const PipelineSpec& spec, double final_error) {
  if (ot.converged) return;
  std::ostringstream msg;
  msg << "optimal transport did not reach the tolerance " << spec.solver.tolerance << " within "
      << spec.solver.max_iterations << " Newton iterations (max relative cell-area error " << final_error
      << "); raise solver.max_iterations or smooth the density";
  throw SolverError("ot", msg.str());
}

std::string file_vertex_name(const LayoutStages& stages, int v) { return file_vertex_name(*stages.input_vertex, v); }

// At most this share of the vertices may lose their OT place to the re-embedding; beyond it the
// density would be lost over a large part of the surface, so the run fails with a message
// instead (alex_face_21k's jagged crop, O-grid: 9340 of 14660 vertices, 32 rings, and with the 9:1
// bump a slope of +2.8).
constexpr double kMaxReembedShare = 0.05;

// The moved parameterisation could not be untangled: say how many triangles and where the first
// one lies on the surface, in the file's vertex ids.
[[noreturn]] void throw_inverted_after_untangle(const LayoutStages& stages, const std::vector<Eigen::Vector2d>& uv,
                                                int count) {
  const TriMesh& mesh = *stages.mesh;
  const std::vector<int> bad = non_positive_faces(mesh.faces, uv);
  std::string where;
  if (!bad.empty()) {
    const auto& f = mesh.faces[bad.front()];
    const Eigen::Vector3d c = (mesh.positions[f[0]] + mesh.positions[f[1]] + mesh.positions[f[2]]) / 3.0;
    char text[320];
    std::snprintf(text, sizeof text, " (the first between %s, %s and %s, near (%.6g, %.6g, %.6g))",
                  file_vertex_name(stages, f[0]).c_str(), file_vertex_name(stages, f[1]).c_str(),
                  file_vertex_name(stages, f[2]).c_str(), c.x(), c.y(), c.z());
    where = text;
  }
  throw SolverError("quads", std::to_string(count) + " triangles stay inverted after moving vertices to their cell "
                                 "centroids and untangling" + where +
                                 ", and no re-embedding by Floater's weights that moves at most " +
                                 std::to_string(static_cast<int>(100 * kMaxReembedShare)) +
                                 " % of the vertices off their OT places untangles them; the grid cannot be pulled "
                                 "back (layout \"auto\" tries the other layout)");
}

// Wall-time budget of the quality post-pass; measured 0.04-15 s on the shared scans at 2000-4000
// quads under load (bench_smoothing), so a bad scan cannot hold a worker for long.
constexpr double kSmoothingSeconds = 20;
// Wall-time budget of all pull-backs of one layout with their post-passes (the plain map's and the
// other grids' where quads stay folded): a later one gets what is left, and none is started once
// it is spent. Without it a scan whose folds no grid removes spent 242 s in the quad stages
// (human_brain_48k's 8:1 stretched variant, both layouts of "auto" with two grids each, load ~5).
constexpr double kQuadStageSeconds = 45;

// The other templates' pull-backs with their post-passes run this many at a time where quads stay
// folded (human_brain_48k's 8:1 stretched variant, auto, uniform: 6 + 4 of them, ~2.3 s each).
constexpr size_t kAlternativesAtOnce = 2;

// Boundary vertices closer on the circle than this share of the mean gap are spread before the
// re-embedding: camelhead_11k stretched 8:1, O-grid, uniform, where untangling left 341 triangles
// inverted, needed nothing more.
constexpr double kCrowdedGapShare = 0.1;

// The O-grid's turns tried, a quarter turn apart / kOGridRotations (the template repeats every
// quarter turn). Why: the disk has no preferred direction, but the OT map's shear does, and the
// central block's grid lines meet it at the turn's angle. Measured (4000 quads, the quality pass
// on, 6 turns 15 degrees apart, 9 shared scans x {uniform, 9:1 bump}): quads outside the gates
// face_modelled_26k bump 46 / 10 / 0 / 0 / 28 / 61, human_face_5k bump 14 / 0 / 0 / 0 / 5 / 19,
// human_brain_48k uniform 102 / 117 / 106 / 35 / 81 / 84. Over the 18 runs the turn chosen by the
// plain pull-back (no post-pass, a tenth of the cost) left 3451 quads outside the gates, the best
// turn of each run 3175, the unturned template 4109.
constexpr int kOGridRotations = 6;
// Where quads stay folded, the template at this many further turns (after the other templates).
constexpr int kOGridRetryTurns = 2;
// The default shape's best-ranked turns that all go through the post-passes where the first
// pick leaves quads outside the gates; the one with the fewest outside is kept. The plain
// pull-back's ranking is a good but not perfect guide: over the 9 shared meshes x {uniform, 9:1
// bump} (4000 quads, auto, the default shape only) the first turn alone left 3451 quads outside
// the gates, the best two 3321, the best three 3218, the best of all six 3175 (cowhead_15k bump
// 651 -> 556, human_brain_48k uniform 81 -> 35).
constexpr int kOGridRivalTurns = 3;
// Beside them, the best-ranked picks of the other shapes (ogrid_shapes). Across shapes the plain
// ranking misleads more: the best three picks of all shapes alone (the same 18 runs) lost to the
// default shape's best three on three runs (human_brain_48k uniform 35 -> 70, camelhead_11k
// uniform 185 -> 209, cowhead_15k bump 556 -> 647) while winning on six.
constexpr int kOGridRivalShapes = 2;

OGridTemplate rotate_ogrid_deg(const OGridTemplate& grid, double deg) {
  return rotate_ogrid(grid, deg * std::numbers::pi / 180);
}

// One O-grid template: which of the shapes (ogrid_shapes' order) at which turn.
struct OGridPick {
  int shape = 0;
  double deg = 0;
};

// Every turn of shapes[first..] as (quads its plain pull-back through the locator's map leaves
// outside the gates, pick), appended to `ranking`, which is then ordered fewest first (ties keep
// the order given: earlier shapes, then smaller turns, so a mesh with nothing to gain keeps the
// default unturned template).
void rank_picks(const ParamLocator& locator, const std::vector<int>& boundary, const std::vector<OGridTemplate>& shapes,
                size_t first, double radius, std::vector<std::pair<long, OGridPick>>& ranking) {
  for (size_t s = first; s < shapes.size(); ++s)
    for (int k = 0; k < kOGridRotations; ++k) {
      const double deg = 90.0 * k / kOGridRotations;
      const OGridTemplate turned = rotate_ogrid_deg(shapes[s], deg);
      ranking.emplace_back(summarize_gates(pull_back_ogrid(locator, boundary, turned, radius)).failing_any,
                           OGridPick{static_cast<int>(s), deg});
    }
  std::stable_sort(ranking.begin(), ranking.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
}

// The ranked picks reordered so that those the post-passes get come first, in ranked order: the
// default shape's first kOGridRivalTurns and the other shapes' first kOGridRivalShapes.
std::vector<OGridPick> post_passed_first(const std::vector<std::pair<long, OGridPick>>& ranking) {
  std::vector<OGridPick> first, rest;
  int default_shape = 0, other_shapes = 0;
  for (const auto& [failing, pick] : ranking) {
    int& taken = pick.shape == 0 ? default_shape : other_shapes;
    const bool post_passed = taken < (pick.shape == 0 ? kOGridRivalTurns : kOGridRivalShapes);
    (post_passed ? first : rest).push_back(pick);
    taken += post_passed;
  }
  first.insert(first.end(), rest.begin(), rest.end());
  return first;
}

// OT, vertex placement, boundary snapping, untangling, pull-back and the report's measures.
// Returns which pull-back made the kept quads: -1 for stages.pull_back, else the index into
// stages.alternative_pull_backs.
int transport_and_pull_back(const LayoutStages& stages, const PipelineSpec& spec, const ProgressSink& progress,
                            std::stop_token stop, const SnapshotRequest& snapshots, PipelineResult& result) {
  PipelineReport& report = result.report;
  const TriMesh& mesh = *stages.mesh;
  report.rho_min = *std::min_element(stages.rho.begin(), stages.rho.end());
  report.rho_max = *std::max_element(stages.rho.begin(), stages.rho.end());
  report.area_fidelity.conformal = area_log_ratio(mesh, stages.problem.points, stages.rho);

  // Moved vertices -> boundary-conforming, untangled parameterisation.
  auto conform = [&](std::vector<Eigen::Vector2d> uv, UntangleResult* untangled, ReembedResult* reembedded) {
    stages.snap_boundary(uv);
    UntangleResult u = untangle(mesh, stages.on_boundary, uv, 100, stages.slide_boundary);
    if (u.inverted_after > 0) {
      // Narrow peninsulas (jagged crops) leave tangles local moves cannot undo.
      const int cap = static_cast<int>(kMaxReembedShare * mesh.num_vertices());
      const ReembedResult r = reembed_around_inverted(mesh, stages.on_boundary, uv, stages.spread_boundary, cap);
      u.inverted_after = r.inverted_after;
      if (reembedded) *reembedded = r;
    }
    if (untangled) *untangled = u;
    return uv;
  };
  // Only an injective map can be repaired; an inverted one is refused before the pull-back.
  auto repaired = [&](std::vector<Eigen::Vector2d> uv) {
    repair_stretch(mesh, stages.on_boundary, stages.rho, uv);
    return uv;
  };
  TransportHook hook;
  if (snapshots.every > 0 && snapshots.write)
    hook = [&](const OtIteration& it, const std::vector<Eigen::Vector2d>& positions) {
      if (it.iteration % snapshots.every != 0) return;
      UntangleResult u;
      std::vector<Eigen::Vector2d> uv = conform(positions, &u, nullptr);
      if (u.inverted_after == 0) uv = repaired(std::move(uv));
      snapshots.write(it.iteration, stages.pull_back(ParamLocator(mesh, uv), nullptr));
    };

  Timer ot_timer;
  const int n = static_cast<int>(stages.problem.points.size());
  const bool brenier = spec.placement == VertexPlacement::brenier;
  const int ot_points = ot_points_to_solve(spec.ot_points, n, requested_quad_count(spec.quads), brenier);
  Transport transport = transport_vertices(stages.problem, mesh, ot_points, brenier, spec.solver, progress, stop, hook);
  const OtResult& ot = transport.ot;
  report.seconds.ot = ot_timer.seconds();
  report.ot_points = transport.points;
  report.ot_resolution = transport.points < n ? "coarse" : "all";
  report.ot_iterations = static_cast<int>(ot.trace.size());
  report.ot_evaluations = ot.evaluations;
  report.ot_converged = ot.converged;
  report.ot_final_max_rel_error = ot.trace.empty() ? ot.initial_max_rel_error : ot.trace.back().max_rel_error;
  throw_unless_converged(ot, spec, report.ot_final_max_rel_error);
  throw_if_stopped(stop);

  Timer quad_timer;
  report_progress(progress, {"quads", 0, 0});
  UntangleResult untangled;
  ReembedResult reembedded;
  std::vector<Eigen::Vector2d> uv = conform(std::move(transport.positions), &untangled, &reembedded);
  report.placement = spec.placement == VertexPlacement::brenier ? "brenier" : "centroid";
  report.inverted_before_repair = untangled.inverted_before;
  report.inverted_after_repair = untangled.inverted_after;
  report.reembedded_vertices = reembedded.vertices;
  report.reembed_rings = reembedded.rings;
  if (untangled.inverted_after > 0) throw_inverted_after_untangle(stages, uv, untangled.inverted_after);
  // The quads through one parameterisation, with the post-passes when asked for. Smoothing off
  // keeps the plain pull-back of the OT map (the paper's result, the template's parameters), so
  // both post-passes go with it.
  struct Candidate {
    std::vector<Eigen::Vector2d> uv;
    QuadMesh quads;
    PullbackStats pullback;
    EquidistributionReport equidistribution;
    std::optional<QuadSmoothingReport> smoothing;
    long folded = 0;
    long outside_gates = 0;
    double min_scaled_jacobian = 0;
    // Fewer folded quads, then (on a tie) the less inverted worst quad.
    bool better_than(const Candidate& other) const {
      return folded != other.folded ? folded < other.folded : min_scaled_jacobian > other.min_scaled_jacobian;
    }
    // Fewer folded quads, then fewer outside the gates.
    bool better_shaped_than(const Candidate& other) const {
      return folded != other.folded ? folded < other.folded : outside_gates < other.outside_gates;
    }
  };
  // `quiet`: reports no progress (for a pull-back run beside another).
  auto quads_through = [&](const ParamLocator& locator, const LayoutStages::PullBack& pull_back,
                           bool quiet = false) {
    Candidate c;
    c.uv = locator.uv();
    c.quads = pull_back(locator, &c.pullback);
    if (spec.quads.smoothing) {
      throw_if_stopped(stop);
      if (!quiet) report_progress(progress, {"smoothing", 0, 0});
      c.equidistribution = equidistribute_quads(c.quads, locator, stages.rho, stages.smoothing_constraints(c.quads));
      QuadSmoothingOptions options;
      options.max_area_change = spec.quads.max_area_change;
      options.time_limit_seconds = std::clamp(kQuadStageSeconds - quad_timer.seconds(), 1.0, kSmoothingSeconds);
      c.smoothing = smooth_quads(c.quads, locator, stages.smoothing_constraints(c.quads), options);
    }
    const QuadGateSummary gates = summarize_gates(c.quads);
    c.folded = gates.non_positive_jacobian;
    c.outside_gates = gates.failing_any;
    c.min_scaled_jacobian = gates.min_scaled_jacobian;
    return c;
  };
  // Candidates through one map: the first here (it reports progress), the others as tasks beside
  // it (the post-passes are serial, and the machine has two cores). Returns once all are done.
  auto candidates_through = [&](const ParamLocator& locator,
                                const std::vector<const LayoutStages::PullBack*>& pull_backs) {
    std::vector<std::optional<Candidate>> out(pull_backs.size());
    tbb::task_group tasks;
    for (size_t i = 1; i < pull_backs.size(); ++i)
      tasks.run([&, i] { out[i] = quads_through(locator, *pull_backs[i], true); });
    try {
      out[0] = quads_through(locator, *pull_backs[0]);
    } catch (...) {
      tasks.wait();
      throw;
    }
    tasks.wait();
    return out;
  };
  // The stretch repair removes most folds, but where it moves a wide sheared patch the grid
  // lands differently and can fold elsewhere (human_brain_48k with the bump: 10 -> 13), so when
  // folds remain the unrepaired map gets its own pull-back and the better one is kept.
  const std::vector<Eigen::Vector2d> repaired_uv = repaired(uv);
  const ParamLocator repaired_locator(mesh, repaired_uv);
  const bool rivals_worth_it = stages.choose_orientation && stages.choose_orientation(repaired_locator);
  // The rivals run beside the first: firsts[0] is the first's, firsts[k] rival k - 1's.
  std::vector<const LayoutStages::PullBack*> first_and_rivals{&stages.pull_back};
  if (rivals_worth_it)
    for (const auto& rival : stages.rival_pull_backs) first_and_rivals.push_back(&rival);
  std::vector<std::optional<Candidate>> firsts = candidates_through(repaired_locator, first_and_rivals);
  Candidate chosen = std::move(*firsts[0]);
  auto time_left = [&] { return quad_timer.seconds() < kQuadStageSeconds; };
  if (chosen.folded > 0 && time_left()) {
    Candidate plain = quads_through(ParamLocator(mesh, uv), stages.pull_back);
    if (plain.better_than(chosen)) chosen = std::move(plain);
  }
  // Where a grid line crosses a crease narrower than a quad, the fold can sit beyond what local
  // node moves repair, but a grid one line off crosses the crease elsewhere: aphrodite_sub_221k
  // with the 9:1 bump, 65 x 62 grid, 1 folded quad; 66 x 62, 65 x 63 and 64 x 62: none.
  // They run two at a time (candidates_through): each starts from the same map, so judging a pair
  // in order, the second ignored once the first leaves no fold, keeps what trying them one after
  // the other would keep.
  int kept = -1;
  const auto& alternatives = stages.alternative_pull_backs;
  for (size_t next = 0; next < alternatives.size() && chosen.folded > 0 && time_left();) {
    throw_if_stopped(stop);
    const size_t count = std::min<size_t>(kAlternativesAtOnce, alternatives.size() - next);
    const std::vector<Eigen::Vector2d> param = chosen.uv;
    std::vector<const LayoutStages::PullBack*> pull_backs;
    for (size_t i = 0; i < count; ++i) pull_backs.push_back(&alternatives[next + i]);
    std::vector<std::optional<Candidate>> batch = candidates_through(ParamLocator(mesh, param), pull_backs);
    for (size_t i = 0; i < count && chosen.folded > 0; ++i)
      if (batch[i]->better_than(chosen)) chosen = std::move(*batch[i]), kept = static_cast<int>(next + i);
    next += count;
  }
  // After the retries, so that a first pull-back whose fold a retry removes is judged by its
  // repaired mesh (cowhead_15k uniform: 1 folded quad and 327 outside the gates, 0 and 354 after
  // the retry; the next turn's 0 and 384).
  for (size_t k = 1; k < firsts.size(); ++k)
    if (firsts[k]->better_shaped_than(chosen))
      chosen = std::move(*firsts[k]), stages.keep_rival(static_cast<int>(k - 1)), kept = -1;
  uv = std::move(chosen.uv);
  result.quads = std::move(chosen.quads);
  report.pullback = chosen.pullback;
  report.equidistribution = chosen.equidistribution;
  report.smoothing = chosen.smoothing;
  report.seconds.quads = quad_timer.seconds();

  report.area_fidelity.after_ot = area_log_ratio(mesh, uv, stages.rho);
  report.num_quads = static_cast<int>(result.quads.quads.size());
  report.num_nodes = static_cast<int>(result.quads.nodes.size());
  report.quality = measure_quad_quality(result.quads);
  report.density_fidelity = density_fidelity(result.quads, rho_at_nodes(result.quads, mesh, uv, stages.rho));
  result.trace.ot = ot.trace;
  result.mesh = mesh;
  result.uv = std::move(uv);
  result.rho = stages.rho;
  return kept;
}

// Sides of the regular polygon standing in for the disk as the OT source: its area exceeds the
// disk's by 3.1e-6 (relative), far below any tolerance a user asks for (the schema's smallest
// useful is 1e-6 on the cells, which are each ~1/n of the area).
constexpr int kDiskPolygonSides = 1024;

struct DiskPrepared {
  DiskMap map;
  std::vector<double> rho;  // per vertex of map.mesh
  OtProblem problem;        // domain = the disk of radius domain_scale (circumscribed polygon)
  double radius = 0;
  StageSeconds seconds;     // conformal, density
};

DiskPrepared prepare_disk_problem(const PolygonSoup& soup, const TriMesh& mesh, const std::vector<int>& input_vertex,
                                  const PipelineSpec& spec, const ProgressSink& progress, std::stop_token stop) {
  DiskPrepared out;
  Timer conformal_timer;
  report_progress(progress, {"conformal", 0, 0});
  out.map = map_to_disk(mesh, {}, progress, stop);
  out.seconds.conformal = conformal_timer.seconds();
  Timer density_timer;
  out.radius = spec.domain_scale;
  out.rho = evaluate_density(field_on_refined_mesh(spec.density, soup, input_vertex, out.map), out.map.mesh.positions);
  out.problem.domain = make_disk_domain(Eigen::Vector2d::Zero(), out.radius, kDiskPolygonSides);
  out.problem.points = out.map.uv;
  out.problem.masses = target_masses(out.rho, vertex_areas(out.map.mesh), out.problem.domain.area());
  out.seconds.density = density_timer.seconds();
  return out;
}

// The O-grid layout: conformal map onto the unit disk, OT from the disk of radius domain_scale,
// the equal-area O-grid template on that disk pulled back.
void run_ogrid_layout(const PolygonSoup& soup, const TriMesh& mesh, const std::vector<int>& input_vertex,
                      const PipelineSpec& spec, const ProgressSink& progress, std::stop_token stop,
                      const SnapshotRequest& snapshots, PipelineResult& result) {
  PipelineReport& report = result.report;
  DiskPrepared prepared = prepare_disk_problem(soup, mesh, input_vertex, spec, progress, stop);
  const DiskMap& map = prepared.map;
  const double radius = prepared.radius;
  report.seconds.conformal = prepared.seconds.conformal;
  report.seconds.density = prepared.seconds.density;
  report.disk_conformal = map.report;
  result.trace.disk_conformal = map.report;

  LayoutStages stages;
  stages.mesh = &map.mesh;
  stages.input_vertex = &input_vertex;
  stages.rho = std::move(prepared.rho);
  stages.problem = std::move(prepared.problem);
  stages.on_boundary.assign(map.mesh.num_vertices(), 0);
  for (int v : map.boundary) stages.on_boundary[v] = 1;

  // The default shape alone until its plain pull-back leaves quads outside the gates; then the
  // other shapes too, built once.
  const std::vector<std::array<int, 2>> shapes = ogrid_shapes(spec.quads.target_count);
  std::vector<OGridTemplate> grids{make_ogrid(shapes[0][0], shapes[0][1])};
  report.domain = stages.problem.domain.bounds();
  stages.snap_boundary = [&](std::vector<Eigen::Vector2d>& uv) {
    snap_to_circle(uv, map.boundary, Eigen::Vector2d::Zero(), radius);
  };
  stages.spread_boundary = [&](std::vector<Eigen::Vector2d>& uv) {
    spread_crowded_on_circle(uv, map.boundary, Eigen::Vector2d::Zero(), radius, kCrowdedGapShare);
  };
  stages.slide_boundary = [radius](int, const Eigen::Vector2d& p) -> std::optional<Eigen::Vector2d> {
    return Eigen::Vector2d(p.normalized() * radius);
  };
  // Templates ranked by the plain pull-back's gate failures, chosen after OT (snapshots during OT
  // use the default unturned template). `primary` is the kept pick; turns_deg its shape's turns
  // in ranked order, the kept one first (the retries' further turns).
  std::vector<OGridPick> ranked{OGridPick{}};
  OGridPick primary;
  std::vector<double> turns_deg(1, 0.0);
  auto keep_pick = [&](const OGridPick& pick) {
    primary = pick;
    turns_deg.assign(1, pick.deg);
    for (const OGridPick& p : ranked)
      if (p.shape == pick.shape && p.deg != pick.deg) turns_deg.push_back(p.deg);
  };
  auto pull_back_pick = [&](const OGridPick& pick, const ParamLocator& locator, PullbackStats* stats) {
    return pull_back_ogrid(locator, map.boundary, rotate_ogrid_deg(grids[pick.shape], pick.deg), radius, stats);
  };
  stages.pull_back = [&](const ParamLocator& locator, PullbackStats* stats) {
    return pull_back_pick(primary, locator, stats);
  };
  stages.choose_orientation = [&](const ParamLocator& locator) {
    std::vector<std::pair<long, OGridPick>> ranking;
    rank_picks(locator, map.boundary, grids, 0, radius, ranking);
    if (ranking.front().first > 0) {
      for (size_t s = 1; s < shapes.size(); ++s) grids.push_back(make_ogrid(shapes[s][0], shapes[s][1]));
      rank_picks(locator, map.boundary, grids, 1, radius, ranking);
    }
    ranked = post_passed_first(ranking);
    keep_pick(ranked.front());
    return ranking.front().first > 0;  // the first pick's plain pull-back leaves quads outside the gates
  };
  for (int k = 1; k < kOGridRivalTurns + kOGridRivalShapes; ++k)
    stages.rival_pull_backs.push_back([&, k](const ParamLocator& locator, PullbackStats* stats) {
      return pull_back_pick(ranked[std::min<size_t>(k, ranked.size() - 1)], locator, stats);
    });
  stages.keep_rival = [&](int k) { keep_pick(ranked[std::min<size_t>(k + 1, ranked.size() - 1)]); };
  // As the rectangle's other grids where quads stay folded: one ring layer more or less, one cell
  // more or less along the square (cowhead_15k's noisy variant, uniform rho: 1 folded quad on
  // 36 x 19 and on 36 x 20 and 37 x 19; none on 36 x 18); then the kept shape at its next two
  // ranked turns (cowhead_15k's round crop, 9:1 bump: 1 folded quad with every template at the
  // first turn, none at 15 degrees; human_brain_48k's ragged crop, uniform: 6 at 30 degrees, 2 at
  // 0 and 15). Each template's cells have equal area, so the density promise holds for any of them.
  struct Variant {
    int dn, dm, turn;
  };
  std::vector<Variant> variants;
  // (A shape make_ogrid takes one line off the default is one line off every other shape too:
  // they have a smaller square and more ring layers.)
  for (const auto [dn, dm] : {std::array{0, 1}, std::array{1, 0}, std::array{0, -1}, std::array{-1, 0}})
    if (is_ogrid_shape(shapes[0][0] + dn, shapes[0][1] + dm)) variants.push_back({dn, dm, 0});
  for (int turn = 1; turn <= kOGridRetryTurns && turn < kOGridRotations; ++turn) variants.push_back({0, 0, turn});
  // The template a variant of the kept pick stands for; a shape one line off that make_ogrid does
  // not take stands for the kept shape itself.
  auto variant_deg = [&](const Variant& v) { return turns_deg[std::min<size_t>(v.turn, turns_deg.size() - 1)]; };
  auto variant_template = [&](const Variant& v) {
    const OGridTemplate& base = grids[primary.shape];
    const bool other_shape = (v.dn != 0 || v.dm != 0) && is_ogrid_shape(base.n + v.dn, base.m + v.dm);
    return rotate_ogrid_deg(other_shape ? make_ogrid(base.n + v.dn, base.m + v.dm) : base, variant_deg(v));
  };
  for (const Variant& v : variants)
    stages.alternative_pull_backs.push_back([&, v](const ParamLocator& locator, PullbackStats* stats) {
      return pull_back_ogrid(locator, map.boundary, variant_template(v), radius, stats);
    });
  stages.smoothing_constraints = [&](const QuadMesh& quads) {
    return disk_constraints(quads, Eigen::Vector2d::Zero(), radius);
  };
  throw_if_squeezed(map.mesh, input_vertex, stages.problem.points, stages.problem.domain);
  const int kept = transport_and_pull_back(stages, spec, progress, stop, snapshots, result);
  const OGridTemplate used =
      kept < 0 ? rotate_ogrid_deg(grids[primary.shape], primary.deg) : variant_template(variants[kept]);
  report.ogrid_n = used.n;
  report.ogrid_m = used.m;
  report.ogrid_rotation_deg = kept < 0 ? primary.deg : variant_deg(variants[kept]);
  result.boundary = map.boundary;
  result.ogrid = used;
  result.disk_radius = radius;
}

// The rectangle layout's stages through one prepared map: OT from the rectangle scaled by
// domain_scale, the regular nx x ny grid pulled back.
void run_rectangle_stages(RectanglePrepared& prepared, const PipelineSpec& spec, const ProgressSink& progress,
                          std::stop_token stop, const SnapshotRequest& snapshots, PipelineResult& result) {
  PipelineReport& report = result.report;
  report.seconds = prepared.seconds;
  const RectangleMap& map = prepared.map;
  const Box2 domain = prepared.problem.domain.bounds();
  const auto [nx, ny] = resolution_for(spec.quads, domain);
  report.conformal = map.report;
  report.domain = domain;
  report.nx = nx;
  report.ny = ny;
  result.trace.conformal = map.report;
  result.sides = map.sides;

  LayoutStages stages;
  stages.mesh = &map.mesh;
  stages.input_vertex = &prepared.input_vertex;
  stages.problem = std::move(prepared.problem);  // the fallback prepares its own
  stages.rho = std::move(prepared.rho);
  stages.on_boundary = boundary_flags(map);
  stages.snap_boundary = [&](std::vector<Eigen::Vector2d>& uv) { snap_to_domain_boundary(uv, domain, map.sides); };
  // A side vertex's neighbours lie on its side (a corner ends two sides), so the chord is the side.
  stages.slide_boundary = [corners = map.corners](int v, const Eigen::Vector2d& p) -> std::optional<Eigen::Vector2d> {
    if (std::find(corners.begin(), corners.end(), v) != corners.end()) return std::nullopt;
    return p;
  };
  auto grid_pull_back = [&](int gx, int gy) -> LayoutStages::PullBack {
    return [&, gx, gy](const ParamLocator& locator, PullbackStats* stats) {
      return pull_back_grid(map.mesh, locator.uv(), domain, map.sides, gx, gy, stats);
    };
  };
  stages.pull_back = grid_pull_back(nx, ny);
  // Only when the spec leaves the grid to target_count (an explicit resolution is kept as asked):
  // one column, then one row more, then one column and one row less.
  if (!spec.quads.resolution) {
    stages.alternative_pull_backs = {grid_pull_back(nx + 1, ny), grid_pull_back(nx, ny + 1)};
    if (nx > 1) stages.alternative_pull_backs.push_back(grid_pull_back(nx - 1, ny));
    if (ny > 1) stages.alternative_pull_backs.push_back(grid_pull_back(nx, ny - 1));
  }
  stages.smoothing_constraints = [&](const QuadMesh& quads) { return rectangle_constraints(quads, domain); };
  transport_and_pull_back(stages, spec, progress, stop, snapshots, result);
  report.nx = result.quads.nx;  // an alternative grid may have been kept
  report.ny = result.quads.ny;
}

// The rectangle layout: conformal map onto a rectangle with four boundary corners, then its stages.
// Where the OT moves a conformal map of a ragged boundary into a tangle untangling cannot undo
// (ragged crop of alex_face_21k with the bump: 3 triangles), the stages run once more on the
// arc-length Floater map of the mesh trimmed of its one-triangle strips, and the report says why.
void run_rectangle_layout(const PolygonSoup& soup, const TriMesh& mesh, const std::vector<int>& input_vertex,
                          const PipelineSpec& spec, const ProgressSink& progress, std::stop_token stop,
                          const SnapshotRequest& snapshots, PipelineResult& result) {
  const PipelineResult start = result;
  RectanglePrepared prepared = prepare_rectangle_problem(soup, mesh, input_vertex, spec, progress, stop);
  try {
    run_rectangle_stages(prepared, spec, progress, stop, snapshots, result);
  } catch (const SolverError& e) {
    if (e.stage() != std::string("quads") || prepared.map.report.path == "floater-arclength") throw;
    const std::string tangled = std::string("on the ") + prepared.map.report.path + " map " + e.what();
    RectanglePrepared fallback = prepare_rectangle_problem(soup, mesh, input_vertex, spec, progress, stop, &tangled);
    fallback.seconds.conformal += prepared.seconds.conformal;
    result = start;
    run_rectangle_stages(fallback, spec, progress, stop, snapshots, result);
  }
}

// Layout "auto" may switch to the other layout when its choice fails, unless the spec pins the
// rectangle (corners or an [nx, ny] grid make no sense on the disk).
bool auto_may_switch(const PipelineSpec& spec) {
  return spec.layout == Layout::automatic && !spec.corners && !spec.quads.resolution;
}

// The check stage: the validated mesh and the layout that will run.
struct CheckedInput {
  TriMesh mesh;
  std::vector<int> input_vertex;  // mesh vertex -> the file's
  LayoutChoice choice;
  double seconds = 0;
};

CheckedInput check_input(const PolygonSoup& soup, const PipelineSpec& spec, const ProgressSink& progress) {
  Timer timer;
  report_progress(progress, {"check", 0, 0});
  CheckedInput out;
  out.mesh = checked_mesh(soup, spec, out.input_vertex);
  out.choice = choose_layout(out.mesh, spec);
  out.seconds = timer.seconds();
  return out;
}

}  // namespace

PreparedProblem prepare_ot_problem(const PolygonSoup& soup, const PipelineSpec& spec,
                                   const ProgressSink& progress, std::stop_token stop) {
  const CheckedInput input = check_input(soup, spec, progress);
  PreparedProblem out;
  out.layout = layout_name(input.choice.layout);
  out.layout_reason = input.choice.reason;
  if (input.choice.layout == Layout::ogrid) {
    DiskPrepared disk = prepare_disk_problem(soup, input.mesh, input.input_vertex, spec, progress, stop);
    out.conformal_path = disk.map.report.path;
    out.problem = std::move(disk.problem);
    out.seconds = disk.seconds;
  } else {
    RectanglePrepared rectangle = prepare_rectangle_problem(soup, input.mesh, input.input_vertex, spec, progress, stop);
    out.conformal_path = rectangle.map.report.path;
    out.problem = std::move(rectangle.problem);
    out.seconds = rectangle.seconds;
  }
  out.seconds.check = input.seconds;
  return out;
}

namespace {

// The layout `input` chose and, with "auto", the other where it fails or folds; report.layout and
// layout_reason say which ran and why.
PipelineResult run_layouts(const PolygonSoup& soup, const CheckedInput& input, const PipelineSpec& spec,
                           const ProgressSink& progress, std::stop_token stop, const SnapshotRequest& snapshots) {
  auto attempt = [&](Layout layout) {
    PipelineResult result;
    result.report.input_vertices = soup.num_vertices();
    result.report.input_faces = soup.num_faces();
    if (layout == Layout::ogrid)
      run_ogrid_layout(soup, input.mesh, input.input_vertex, spec, progress, stop, snapshots, result);
    else
      run_rectangle_layout(soup, input.mesh, input.input_vertex, spec, progress, stop, snapshots, result);
    return result;
  };
  LayoutChoice choice = input.choice;
  PipelineResult result;
  try {
    result = attempt(choice.layout);
  } catch (const SolverError& first) {
    // "auto" promises a mesh from whichever layout works; an explicit layout is honoured. Both
    // layouts fail differently: the disk map squeezes elongated surfaces far more than the
    // rectangle, the rectangle's corners can sit badly on a ragged boundary.
    if (!auto_may_switch(spec)) throw;
    const Layout other = choice.layout == Layout::ogrid ? Layout::rectangle : Layout::ogrid;
    const std::string failed = std::string(layout_name(choice.layout)) + " layout failed (" + first.stage() +
                               ": " + first.what() + ")";
    try {
      result = attempt(other);
    } catch (const SolverError& second) {
      throw SolverError(second.stage(), "both layouts failed: the " + failed + "; the " + layout_name(other) +
                                            " layout failed too (" + second.stage() + ": " + second.what() + ")");
    }
    choice.reason += "; the " + failed + ", so the " + layout_name(other) + " layout ran";
    choice.layout = other;
  }
  // A folded quad is an invalid element: where the chosen layout leaves some, "auto" also runs the
  // other and keeps the mesh with fewer (the first on a tie). Measured at 4000 quads, uniform rho:
  // cowhead_15k left 12 folded quads on the O-grid (auto's choice) and none on the rectangle in
  // session 4; since session 6's fold repair neither leaves any (with the post-passes off: 111
  // against 43).
  const long folded = result.report.quality.non_positive_jacobian;
  if (folded > 0 && auto_may_switch(spec) && choice.layout == input.choice.layout) {
    const Layout other = choice.layout == Layout::ogrid ? Layout::rectangle : Layout::ogrid;
    const std::string left = "the " + std::string(layout_name(choice.layout)) + " layout left " +
                             std::to_string(folded) + " folded quad(s)";
    try {
      PipelineResult alternative = attempt(other);
      const long other_folded = alternative.report.quality.non_positive_jacobian;
      if (other_folded < folded) {
        result = std::move(alternative);
        choice.reason += "; " + left + ", the " + layout_name(other) + " layout " + std::to_string(other_folded) +
                         ", so its mesh is kept";
        choice.layout = other;
      } else {
        choice.reason += "; " + left + ", the " + layout_name(other) + " layout " + std::to_string(other_folded) +
                         ", so the first is kept";
      }
    } catch (const SolverError& e) {
      choice.reason += "; " + left + ", the " + layout_name(other) + " layout failed (" + e.stage() + ": " +
                       e.what() + ")";
    }
  }
  result.report.layout = layout_name(choice.layout);
  result.report.layout_reason = choice.reason;
  return result;
}

// `input` with its parts narrower than a quad trimmed (narrow_parts.h), the vertex ids still the
// file's; empty when nothing would go, what is left is no disk, or the spec names corners (never
// trimmed).
std::optional<CheckedInput> without_narrow_parts(const CheckedInput& input, const PipelineSpec& spec, double width,
                                                 BoundaryTrim& trim) {
  if (spec.corners) return std::nullopt;
  std::optional<BoundaryTrim> trimmed = trim_narrow_parts(input.mesh, width);
  if (!trimmed) return std::nullopt;
  trim = std::move(*trimmed);
  CheckedInput out;
  out.mesh = trim.mesh;
  for (int v : trim.old_vertex) out.input_vertex.push_back(input.input_vertex[v]);
  out.choice = choose_layout(out.mesh, spec);
  return out;
}

}  // namespace

PipelineResult run_pipeline(const PolygonSoup& soup, const PipelineSpec& spec,
                            const ProgressSink& progress, std::stop_token stop,
                            const SnapshotRequest& snapshots) {
  Timer total;
  const CheckedInput input = check_input(soup, spec, progress);
  PipelineResult result;
  try {
    result = run_layouts(soup, input, spec, progress, stop, snapshots);
  } catch (const SolverError& whole) {
    // A jagged crop's peninsulas and fringes narrower than a quad are squeezed by either map
    // beyond what the OT and untangling undo (bench/make_scan_variants.py's jagged crops: 14 of 14
    // failed); no quad of the requested size resolves them anyway, so they go, and the report
    // and a warning say how much.
    // Not when the OT ran out of iterations: that is the spec's budget, not the mesh's shape.
    if (whole.stage() == std::string("ot")) throw;
    const double width = quad_size(input.mesh, spec.quads);
    BoundaryTrim trim;
    const std::optional<CheckedInput> trimmed = without_narrow_parts(input, spec, width, trim);
    if (!trimmed) throw;
    report_progress(progress, {"trim", 0, 0});  // a watcher sees why the stages start over
    try {
      result = run_layouts(soup, *trimmed, spec, progress, stop, snapshots);
    } catch (const SolverError& again) {
      char text[200];
      std::snprintf(text, sizeof text, "; with its parts narrower than a quad (%.3g) trimmed (%d triangles, %.1f %% of "
                    "the area) it failed too: ", width, trim.faces_removed, 100 * trim.area_fraction);
      throw SolverError(again.stage(), whole.what() + std::string(text) + again.what());
    }
    result.report.narrow_trim = PipelineReport::NarrowTrim{trim.faces_removed, trim.area_fraction, width, whole.what()};
  }
  result.report.seconds.check = input.seconds;
  result.report.seconds.total = total.seconds();
  result.report.warnings = report_warnings(result.report);
  return result;
}

}  // namespace otquad
