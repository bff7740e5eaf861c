#pragma once
// Quad meshes pulled back from a parameter domain onto the surface.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/common/box2.h"
#include "core/common/stats.h"
#include "core/mesh/tri_mesh.h"

namespace otquad {

struct QuadMesh {
  std::vector<Eigen::Vector3d> nodes;     // on the surface
  std::vector<Eigen::Vector2d> params;    // each node's parameter-domain position
  std::vector<int> node_triangle;         // input-mesh triangle holding each node
  std::vector<std::array<int, 4>> quads;  // node ids, oriented like the input surface
  int nx = 0, ny = 0;                     // for a structured grid: node (i, j) = j * (nx + 1) + i
};

// Grid size for about `target_count` square cells on a domain of aspect `width / height`.
std::array<int, 2> grid_resolution(int target_count, double aspect);

struct PullbackStats {
  int nodes_outside = 0;   // nodes no triangle contained (snapped to the nearest triangle; border
                           // nodes among them still go on the boundary polyline)
  double seconds = 0;
};

// The regular nx x ny grid on `domain`, pulled back through the piecewise-linear inverse of `uv`
// (a bijective map of `mesh` onto `domain` whose boundary covers the domain's boundary, with
// sides[k] the boundary vertices on side k from corner k to corner k+1). Border nodes are placed
// on the surface's boundary polyline, corner nodes on the corner vertices.
//  - Node (i, j) has params lo + (i W / nx, j H / ny); interior nodes are the barycentric
//    interpolation in the uv triangle holding them most deeply (ties: lowest triangle id), so the
//    result is deterministic. A node no triangle holds takes the nearest one, clamped.
//  - Quad (i, j) = nodes (i,j), (i+1,j), (i+1,j+1), (i,j+1): counter-clockwise in the parameter
//    domain, which is the input's orientation because uv preserves it (faces counter-clockwise in
//    3D stay counter-clockwise in uv). If most uv triangles are clockwise instead (the sides run
//    against the mesh's boundary direction), the quads are reversed to still match the input.
//  - Sides: side 0 is y = lo.y with x increasing, 1 is x = hi.x with y increasing, 2 is y = hi.y
//    with x decreasing, 3 is x = lo.x with y decreasing; sides[k].back() == sides[k+1].front().
// Throws InputError: "bad-resolution" (nx or ny < 1), "bad-domain", "uv-size", "uv-not-finite",
// "empty-mesh", "bad-face-index", "bad-sides" (short, out of range, or not chained corner to
// corner), "side-order" (a side vertex before its predecessor along the side).
QuadMesh pull_back_grid(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv,
                        const Box2& domain, const std::array<std::vector<int>, 4>& sides, int nx,
                        int ny, PullbackStats* stats = nullptr);

// The element gates users ask of every quad (issue 5): scaled Jacobian >= 0.3 and every corner
// angle within [30, 150] degrees.
inline constexpr double kGateScaledJacobian = 0.3;
inline constexpr double kGateMinAngleDeg = 30.0, kGateMaxAngleDeg = 150.0;

// One quad's shape measures (definitions at measure_quad_quality).
struct QuadShape {
  double scaled_jacobian = 0, min_angle_deg = 0, max_angle_deg = 0, edge_ratio = 0, warp_deg = 0;
};
QuadShape measure_quad_shape(const std::array<Eigen::Vector3d, 4>& corners);

// A quad among the worst, located so a user can find it.
struct QuadDefect {
  int quad = -1;
  QuadShape shape;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();        // mean of its nodes, on the surface
  Eigen::Vector2d param_centre = Eigen::Vector2d::Zero();  // mean of its nodes' parameters
  bool has_param = false;                                  // the mesh carried parameters
  // The gates it fails: "scaled-jacobian<=0", "scaled-jacobian<0.3", "angle<30", "angle>150".
  std::vector<std::string> fails;
};

struct QuadQuality {
  Summary scaled_jacobian;    // per quad: min over the 4 corners of the normalised Jacobian
  long non_positive_jacobian = 0;
  Summary min_angle_deg, max_angle_deg;  // per quad
  Summary edge_ratio;         // per quad: longest / shortest edge
  Summary warp_deg;           // per quad: angle between the normals of its two triangle splits
  int worst_quad = -1;        // lowest scaled Jacobian
  // Gate counts: quads below the scaled-Jacobian gate, quads with a corner outside the angle
  // gate (split by side), and quads failing any gate.
  long below_sj_0_3 = 0;
  long angle_outside_30_150 = 0, angle_below_30 = 0, angle_above_150 = 0;
  long failing_any_gate = 0;
  // Up to worst_count quads, lowest scaled Jacobian first (ties: lowest id), whether or not they
  // fail a gate: the worst of a good mesh are still worth knowing.
  std::vector<QuadDefect> worst;
};

inline constexpr int kDefaultWorstCount = 20;

// Per quad (corners p0..p3, normal n = Newell normal of the quad itself, no surface normals):
//  - scaled Jacobian: min over corners of ((p_next - p) x (p_prev - p)) . n / (|..| |..|), in
//    [-1, 1], 1 for a rectangle, <= 0 for a non-convex, inverted or degenerate quad;
//  - corner angles in degrees, signed by n (a reflex or inverted corner reads > 180);
//  - edge ratio longest / shortest edge (capped at 1e9 for a collapsed edge);
//  - warp: the larger over the two diagonal splits of the angle between the two triangles'
//    normals, degrees (0 for a planar quad).
// Throws InputError("bad-quad-index") for a quad referring to a missing node, and
// InputError("bad-worst-count") for a negative worst_count.
QuadQuality measure_quad_quality(const QuadMesh& quads, int worst_count = kDefaultWorstCount);

// Writes by extension (case-insensitive): .obj, .vtk (legacy ASCII UNSTRUCTURED_GRID, cell type
// 9), .msh (Gmsh 2.2 ASCII, element type 3, physical and elementary tag 1), .inp (Abaqus: *NODE,
// *ELEMENT TYPE=S4 ELSET=QUADS). Ids are 1-based except in VTK. Written to path + ".tmp",
// flushed and renamed, so `path` is either the old file or the complete new one.
// Throws InputError("unsupported-format") for another extension, InputError("write-failed")
// when the file cannot be written, InputError("bad-quad-index") for a broken mesh.
void write_quad_mesh(const std::string& path, const QuadMesh& quads);
bool is_supported_quad_output(const std::string& path);

}  // namespace otquad
