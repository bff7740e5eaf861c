#pragma once
// The whole job: a validated disk mesh and a density spec in, a density-controlled quad mesh and
// its report and convergence trace out. Composes conformal -> density -> ot -> quad.
#include <array>
#include <functional>
#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "core/common/progress.h"
#include "core/common/stats.h"
#include "core/conformal/disk_map.h"
#include "core/conformal/rectangle_map.h"
#include "core/density/density.h"
#include "core/mesh/tri_mesh.h"
#include "core/ot/semi_discrete_ot.h"
#include "core/pipeline/ot_resolution.h"
#include "core/pipeline/quad_equidistribution.h"
#include "core/quad/ogrid.h"
#include "core/quad/quad_mesh.h"
#include "core/quad/quad_smoothing.h"

namespace otquad {

struct QuadTarget {
  int target_count = 4000;                      // used when resolution is empty
  std::optional<std::array<int, 2>> resolution; // [nx, ny]
  // The post-passes: quads equidistributed (core/pipeline/quad_equidistribution.h), then the
  // quality pass (core/quad/quad_smoothing.h): nodes moved in the parameter domain to repair
  // folded and badly shaped quads, each quad's parameter area kept within max_area_change of its
  // area before the pass. Off: the plain pull-back of the OT map.
  bool smoothing = true;
  double max_area_change = QuadSmoothingOptions{}.max_area_change;
};

// Where each vertex goes in the parameter domain once OT has converged. The paper moves vertices
// to their power-cell centroids; the gradient of the discrete Brenier potential (a local
// quadratic fit of the weights) is smoother and keeps triangle areas much closer to their
// targets (alex_face_21k, uniform rho: Figure-9 std 0.028 against 0.10 for centroids).
enum class VertexPlacement { brenier, centroid };

// The parameter domain: the rectangle with a structured grid, the unit disk with an O-grid, or
// the rectangle only when the boundary has four clear corners (layout_choice.h). With
// "automatic", when the chosen layout fails with a SolverError or leaves folded quads, the other
// one runs too (unless the spec pins the rectangle) and the mesh with fewer folded quads is kept;
// the report's layout_reason says so. Snapshots written by the attempt not kept are not removed.
enum class Layout { rectangle, ogrid, automatic };

struct PipelineSpec {
  DensityField density;
  std::optional<std::array<int, 4>> corners;  // input vertex ids; automatic if empty
  QuadTarget quads;
  OtOptions solver;           // tolerance, max_iterations
  OtPoints ot_points;         // how many points the OT resolves (ot_resolution.h)
  double domain_scale = 1.1;  // OT source = conformal rectangle scaled about its centre
  VertexPlacement placement = VertexPlacement::brenier;
  Layout layout = Layout::rectangle;
};

struct StageSeconds {
  double load = 0, check = 0, conformal = 0, density = 0, ot = 0, quads = 0, write = 0, total = 0;
};

// The paper's Figure 9 measure over the mesh's triangles:
// r_t = log((|t_2D| / |Omega|) / (rho_t |t_3D| / integral of rho)), rho_t the mean of its corners.
struct AreaFidelity {
  Summary conformal;  // the conformal map alone
  Summary after_ot;   // the final parameterisation
};

// Regression of log(quad surface area) on log(rho at the quad): the promise is slope -1, R^2 1.
inline constexpr double kDensitySlopeTolerance = 0.1, kDensityMinRSquared = 0.9;
struct DensityFidelity {
  double slope = 0, intercept = 0, r_squared = 0;
  long quads = 0;
};

struct PipelineReport {
  int input_vertices = 0, input_faces = 0;
  StageSeconds seconds;
  ConformalReport conformal;                 // layout rectangle
  std::optional<DiskMapReport> disk_conformal;  // layout ogrid (then `conformal` is unused)
  std::string layout = "rectangle";   // the one that ran
  std::string layout_reason;
  Box2 domain;
  int ot_iterations = 0, ot_evaluations = 0;
  bool ot_converged = false;
  double ot_final_max_rel_error = 0;  // on the points the OT resolved
  int ot_points = 0;                  // points the Newton iterations resolved
  std::string ot_resolution;          // "all" or "coarse" (weights prolonged to every vertex)
  double rho_min = 0, rho_max = 0;
  AreaFidelity area_fidelity;
  std::string placement;  // "brenier" or "centroid"
  int inverted_before_repair = 0, inverted_after_repair = 0;
  // Vertices re-solved by Floater's weights around tangles untangling left (boundary_conform.h),
  // and within how many rings of them; 0 when none were left.
  int reembedded_vertices = 0, reembed_rings = 0;
  // When the whole mesh failed, its parts narrower than `width` (a quad's size) were trimmed
  // (core/mesh/narrow_parts.h) and the rest meshed; `failure` is what the whole mesh met.
  struct NarrowTrim {
    int faces = 0;
    double area_fraction = 0, width = 0;
    std::string failure;
  };
  std::optional<NarrowTrim> narrow_trim;
  int nx = 0, ny = 0;              // layout rectangle: the grid's cells
  int ogrid_n = 0, ogrid_m = 0;    // layout ogrid: central block n x n, ring blocks n x m (ogrid_shapes)
  double ogrid_rotation_deg = 0;   // layout ogrid: the template's turn (rank_picks, then kOGridRivalTurns)
  int num_quads = 0, num_nodes = 0;
  PullbackStats pullback;
  EquidistributionReport equidistribution;      // before the quality pass; zeros when smoothing is off
  std::optional<QuadSmoothingReport> smoothing;  // when the post-pass ran
  QuadQuality quality;
  DensityFidelity density_fidelity;
  std::vector<std::string> warnings;  // report_warnings (core/pipeline/report_warnings.h)
};

struct PipelineTrace {
  ConformalReport conformal;                    // layout rectangle
  std::optional<DiskMapReport> disk_conformal;  // layout ogrid
  std::vector<OtIteration> ot;
};

struct PipelineResult {
  QuadMesh quads;
  PipelineReport report;
  PipelineTrace trace;
  // For pictures: the final parameterisation and rho per vertex of the refined mesh.
  TriMesh mesh;
  std::vector<Eigen::Vector2d> uv;
  std::vector<double> rho;
  std::array<std::vector<int>, 4> sides;  // layout rectangle: boundary vertices per side (as RectangleMap)
  std::vector<int> boundary;              // layout ogrid: boundary loop on the circle (as DiskMap)
  std::optional<OGridTemplate> ogrid;     // layout ogrid: the template, on the unit disk
  double disk_radius = 0;                 // layout ogrid: the OT disk's radius (uv and params live on it)
};

// Called every `every` accepted Newton steps with the quad mesh pulled back through the current
// (centroid) parameterisation, like the paper's Figures 1 and 11.
struct SnapshotRequest {
  int every = 0;  // 0: none
  std::function<void(int iteration, const QuadMesh&)> write;
};

// The stages up to the OT problem: validated mesh, layout choice, conformal map, rho and the
// target masses.
struct PreparedProblem {
  std::string layout;          // "rectangle" or "ogrid" (the one run_pipeline would run)
  std::string layout_reason;
  std::string conformal_path;  // which path the conformal map took
  OtProblem problem;           // points = conformal uv, masses = rho * vertex area; the domain is the
                               // scaled rectangle or the circumscribed disk polygon
  StageSeconds seconds;        // check, conformal, density filled
};

// Same contract as run_pipeline below, stopping before the OT solve (`otquad ot --dump`).
PreparedProblem prepare_ot_problem(const PolygonSoup& soup, const PipelineSpec& spec,
                                   const ProgressSink& progress = {}, std::stop_token stop = {});

// `soup` is the mesh as read; spec vertex ids, corners and vertex_scale use its numbering.
// Callers normally validate first (validate_mesh) to answer bad meshes with the report; here an
// invalid mesh throws InputError("invalid-mesh") and a spec that does not fit the mesh
// InputError("invalid-spec") naming the JSON pointer. Also throws SolverError and Cancelled.
PipelineResult run_pipeline(const PolygonSoup& soup, const PipelineSpec& spec,
                            const ProgressSink& progress = {}, std::stop_token stop = {},
                            const SnapshotRequest& snapshots = {});

}  // namespace otquad
