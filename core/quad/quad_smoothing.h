#pragma once
// Quad-quality post-pass: moves quad nodes in the parameter domain, re-maps them to the surface
// through the piecewise-linear parameterisation, and so repairs the surface quads the OT map
// shears (folded or with corner angles outside the gates) while keeping every quad's parameter
// area near its template area, which is what keeps surface area proportional to 1 / rho.
// The quad mesh is treated generically (nodes, quads, per-node role), so it serves the
// rectangle grid and the O-grid alike.
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "core/common/box2.h"
#include "core/quad/param_locator.h"
#include "core/quad/quad_mesh.h"

namespace otquad {

enum class NodeRole : unsigned char {
  free,      // interior: moves anywhere in the domain
  boundary,  // slides along the domain boundary (through NodeConstraints::project)
  fixed,     // never moves (rectangle corners)
};

struct NodeConstraints {
  std::vector<NodeRole> role;  // one per node
  // The point of the domain boundary a boundary node moves to when asked to go to p. Called only
  // for nodes whose role is boundary; must be deterministic and thread-safe.
  std::function<Eigen::Vector2d(int node, const Eigen::Vector2d& p)> project;
};

// Rectangle `domain`: nodes on the mesh's topological boundary slide along the side their
// parameter lies on (one coordinate clamped to the side, the other to the side's extent); the
// nodes at the domain's corners are fixed. Throws InputError("params-size") when the mesh has no
// parameter per node, InputError("bad-quad-index") for a broken mesh.
NodeConstraints rectangle_constraints(const QuadMesh& quads, const Box2& domain);

// Disk of `radius` about `centre` (the O-grid template): topological boundary nodes slide on the
// circle (projection normalises the radius); `fixed_nodes` never move. Same errors.
NodeConstraints disk_constraints(const QuadMesh& quads, const Eigen::Vector2d& centre = {0, 0},
                                 double radius = 1.0, const std::vector<int>& fixed_nodes = {});

struct QuadSmoothingOptions {
  // A quad "needs work" while its gate score (see gate_score) is below 1 + score_margin, so the
  // pass aims a little inside the gates rather than exactly at them.
  double score_margin = 0.1;
  // Hard bound on |parameter area / template area - 1| of every quad the pass touches; the
  // template area is the quad's parameter area when the pass starts.
  double max_area_change = 0.25;
  int max_rounds = 40;  // of the energy rounds (fold repair has its own, at most 40)
  // Nodes within this many quad rings of a quad that needs work may move; the ring grows from 1
  // when a round stops making progress. 4 rather than 2 for the gates: on the O-grid of
  // face_modelled_26k with a 9:1 bump, ring 2 left 46 quads outside the angle gate and ring 4 12
  // (+0.1 s); on aphrodite_sub_221k (4000 quads) rings 3 and 4 cost 0.11 and 0.12 CPU s for 3 %
  // fewer quads outside the angle gate.
  int max_ring = 4;
  int steps_per_node = 3;      // descent steps per node visit
  double time_limit_seconds = 60;
};

// Gate counts and extremes of a quad mesh (measure_quad_quality's definitions).
struct QuadGateSummary {
  double min_scaled_jacobian = 0, min_angle_deg = 0, max_angle_deg = 0;
  long non_positive_jacobian = 0, below_sj_0_3 = 0, angle_outside_30_150 = 0, failing_any = 0;
};

struct QuadSmoothingReport {
  QuadGateSummary before, after;
  int rounds = 0;
  long nodes_moved = 0;          // distinct nodes whose parameter changed
  long node_moves = 0;           // accepted steps
  double max_area_change = 0;    // max over quads of |parameter area / template area - 1|
  double max_param_shift = 0;    // largest node displacement in the parameter domain
  int nodes_off_surface = 0;     // nodes not on the PL image of their parameter at the start
                                 // (beyond 1e-9 x the mesh's bounding-box diagonal), e.g. the
                                 // O-grid's rim nodes interpolated along the boundary by angle
  double seconds = 0;
};

// Quality of one quad in gate units: min(scaled Jacobian / 0.3, min angle / 30,
// (180 - max angle) / 30). >= 1 exactly when the quad passes every gate, <= 0 when it is
// folded, reflex or degenerate.
double gate_score(const QuadShape& shape);

QuadGateSummary summarize_gates(const QuadMesh& quads);

// Improves the worst quads of `quads` in place, worst first: each round takes the quads below
// the target score, and moves the movable nodes near them, one at a time, a few steps each on an
// energy of their incident quads (corner angles outside the gates, a weak squareness term,
// parameter-area change). A step is the best of a few candidates (towards the parameter point
// whose surface point is the mean of the node's neighbours, along the energy's descent
// direction, a fixed pattern of short steps), accepted only when (a) the parameter quads stay convex with
// the same orientation and within max_area_change of their template area, (b) free nodes stay
// inside the parameterisation, (c) no incident quad ends worse than the worst incident quad was
// before, unless it stays safely inside the gates. Moved nodes get nodes[n] = the surface point
// of params[n] and node_triangle[n] its triangle; unmoved nodes keep theirs. A quad that gained
// less than 0.03 in gate score in a round stops drawing its nodes into the next (until the ring
// grows), and the rounds end when they stall at max_ring; then the quads still folded or nearly
// so (scaled Jacobian < 0.05, for an inverted quad also measured against the surface normal) get
// fold-repair rounds: their nodes move to raise the lowest scaled Jacobian of their quads
// (max-min, whatever the energy), under guarantees (a) and (b); quads still folded after those get
// wider rounds, kept only when they leave fewer folded quads, and if folds remain, wider rounds
// again whose area bound is max(max_area_change, 0.5), on the same condition. Deterministic (but the time
// limit can end it early). Quads at fixed nodes whose surface corner is outside the angle gate
// cannot be repaired; nor can wide sheared regions in general: moves are local and area bounded,
// so a wide shear the OT map leaves can only be reduced; nor folds where the PL map itself is
// degenerate (uv triangles of zero area, boundary stretches inside one triangle)
// (bench/bench_smoothing.cpp).
// Throws InputError: "params-size" (params or node_triangle not one per node), "params-not-finite",
// "constraints-size" (role not one per node), "no-projection" (boundary nodes but no projection),
// "bad-quad-index", "bad-options".
QuadSmoothingReport smooth_quads(QuadMesh& quads, const ParamLocator& locator,
                                 const NodeConstraints& constraints,
                                 const QuadSmoothingOptions& options = {});

}  // namespace otquad
