#pragma once
// Damped Newton on the convex vertex-scaling (CETM, discrete Yamabe) energy of
// Springborn-Schroeder-Pinkall 2008: lengths l'_ij = l_ij exp((u_i + u_j) / 2), gradient
// Theta - angle sum, Hessian the cotangent Laplacian of the current metric.
#include <array>
#include <memory>
#include <stop_token>
#include <string>
#include <vector>

#include "core/common/progress.h"
#include "core/conformal/laplacian_system.h"
#include "core/conformal/newton_trace.h"
#include "core/mesh/topology.h"
#include "core/mesh/tri_mesh.h"

namespace otquad::conformal_detail {

struct CetmOptions {
  double angle_tolerance = 1e-10;  // max |Theta_i - angle sum_i|, radians
  int max_iterations = 60;
  // Return (stopped_at_flat) once the angle error is below kFlatCheckError while some triangle is
  // flat, or earlier for a persistently flat one (kPersistentFlatIterates): the caller splits it and re-solves, so converging further here would be wasted (and
  // Newton is slow with degenerate triangles).
  bool stop_at_flat = false;
};

// Radians. 1e-2 rather than 1e-3 saves aphrodite_sub_221k one Newton iteration (~0.3 s) for the
// same split and map statistics, as on the other shared meshes mapped by Newton (0.05 split
// human_face_5k's triangles twice more and changed its quasi-conformal mean).
inline constexpr double kFlatCheckError = 1e-2;
// Also return (stopped_at_flat) once one triangle has been flat in this many consecutive iterates
// while the angle error is below kPersistentFlatError and at most kMaxPersistentFlat triangles are
// flat: such an isolated triangle stays flat at the solution, and the line search crawls past it
// (aphrodite_sub_221k spent 4 of its 7 first-round iterations there). Measured, Newton iterations
// on the shared meshes: aphrodite_sub_221k 12 -> 10, aphrodite_56k 12 -> 9, human_face_5k 21 -> 18
// (3 flat splits instead of 1), the others unchanged. Without the error bound human_face_5k split
// at error 2.2 and fell back to the harmonic map; without the count camelhead_11k (20-30 flat
// triangles all along, a region still settling) split 30 edges instead of 25, and its fallback
// map then folded a quad downstream.
inline constexpr int kPersistentFlatIterates = 3;
inline constexpr double kPersistentFlatError = 0.5;  // radians
inline constexpr int kMaxPersistentFlat = 4;

struct CetmResult {
  bool converged = false;
  bool stopped_at_flat = false;    // see CetmOptions::stop_at_flat (converged is then false)
  std::string failure;             // why not (empty when converged)
  std::vector<double> u;           // per vertex
  std::vector<double> lengths;     // per edge, final metric (scaled to unit input area)
  int iterations = 0;
  double max_angle_error = 0;      // of `lengths`
  int degenerate_faces = 0;        // faces breaking the triangle inequality under `lengths`
  // Faces that are flat or nearly so (an angle above pi - kNearFlatAngle) under `lengths`, with the
  // corner holding that angle: the edge opposite is where a split helps.
  std::vector<std::array<int, 2>> flat_corners;  // (face, corner)
  std::vector<NewtonStep> trace;                 // per iteration taken
};

inline constexpr double kNearFlatAngle = 1e-6;  // radians

// The surface's edge lengths times `scale`, per edge of `topology`: the metric Newton starts from.
std::vector<double> scaled_lengths(const TriMesh& mesh, const EdgeTopology& topology, double scale);

// The Hessian's system: every vertex but `fixed_vertex` free (its u stays 0: the energy is invariant
// under a common shift), columns in vertex order, so vertices appended later get the last columns.
// `ordering`: see LaplacianSystem (e.g. the ordering of the unrefined mesh's system, extended).
std::unique_ptr<LaplacianSystem> make_cetm_system(const TriMesh& mesh, const EdgeTopology& topology,
                                                  int fixed_vertex, std::vector<int> ordering = {});

// For the system of the same mesh refined by appending vertices (same fixed vertex): `old`'s
// ordering with the new columns appended in order, which keeps its fill low and skips the
// ordering, the expensive part of the analysis (~0.25 s at 221k vertices). Empty when `old` was
// never analysed, when `fixed_vertex` is not `old`'s fixed vertex (the columns then differ), or
// when more than kMaxAppendedColumns vertices were appended: eliminated last, they form a dense
// block (human_brain_48k's jagged crop, 4447 appended to 33267: 0.85 s per factorization
// instead of 0.03 s).
inline constexpr int kMaxAppendedColumns = 500;
std::vector<int> extended_ordering(const LaplacianSystem& old, int fixed_vertex, int num_vertices);

// The Hessian at u = 0 into `system`'s values, as solve_cetm's first evaluation writes it: a
// factorization of it made beforehand then serves as the exact first step.
void assemble_initial_hessian(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<double>& lengths0,
                              LaplacianSystem& system);

// `lengths0` per edge (edge ids of `topology`), `target` per vertex (radians).
// `initial_u` per vertex (empty: all 0) warm-starts a re-solve after refinement.
// `system` from make_cetm_system for this mesh (its values are overwritten); a factorization it
// holds preconditions the first step, so call forget_factorization() when it is of another problem.
CetmResult solve_cetm(const TriMesh& mesh, const EdgeTopology& topology, const std::vector<double>& lengths0,
                      const std::vector<double>& target, const std::vector<double>& initial_u,
                      LaplacianSystem& system, const CetmOptions& options, const ProgressSink& progress,
                      const std::stop_token& stop);

}  // namespace otquad::conformal_detail
