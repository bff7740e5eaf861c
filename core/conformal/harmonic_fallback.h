#pragma once
// The fallback map that is always bijective: the mixed-boundary harmonic pair (Gu's extremal
// length; notes A.3) and, if that folds, Floater's mean-value map with the same boundary.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/conformal/disk_sides.h"
#include "core/mesh/topology.h"
#include "core/mesh/tri_mesh.h"

namespace otquad::conformal_detail {

// Non-negative cotangent weights per edge ((cot a + cot b) / 2, clamped to a small positive floor
// so the discrete maximum principle holds and the graph stays connected).
std::vector<double> clamped_cotan_weights(const TriMesh& mesh, const EdgeTopology& topology);

// x: 0 on side 3, 1 on side 1, natural (Neumann) on sides 0 and 2; y likewise with sides 0 and 2.
// Returns positions (x, (H/W) y) with H/W = sqrt(E_x / E_y) from the Dirichlet energies, so the
// sides are exactly on the lines x = 0, x = 1, y = 0, y = H/W.
std::vector<Eigen::Vector2d> mixed_harmonic_rectangle(const TriMesh& mesh, const EdgeTopology& topology,
                                                      const DiskSides& sides);

// Per face, the surface lengths of the edges opposite its corners (the face_lengths below, for
// the surface's own metric).
std::vector<std::array<double, 3>> surface_face_lengths(const TriMesh& mesh);

// The same for a metric given per edge of `topology` (a CETM metric's lengths).
std::vector<std::array<double, 3>> metric_face_lengths(const EdgeTopology& topology, const std::vector<double>& lengths);

// Re-solves the vertices with fixed[v] == 0 with Floater's mean-value weights computed from
// `face_lengths` (per face, the length of the edge opposite corner k), the other vertices' uv
// being the boundary values. The weights are positive for any triangle shape, so with a convex
// boundary the result is bijective (Floater 2003). Non-symmetric: SparseLU. `what` names the
// caller in the SolverError thrown if the factorisation fails.
void solve_mean_value_interior(const TriMesh& mesh, const std::vector<std::array<double, 3>>& face_lengths,
                               const std::vector<char>& fixed, std::vector<Eigen::Vector2d>& uv,
                               const std::string& what);

// Keeps the boundary positions of `uv` (made strictly monotone along each side if needed) and
// re-solves the interior with Floater's mean-value weights (positive for any triangle shape).
void floater_interior(const TriMesh& mesh, const EdgeTopology& topology, const DiskSides& sides,
                      std::vector<Eigen::Vector2d>& uv);

// The rectangle map by Floater's mean-value weights in a given metric: side k's vertices at the
// cumulative lengths side_arcs[k] (from corner k, scaled to the side), the interior solved with
// `face_lengths` (per face, the length opposite corner k). `what` names the caller in errors.
std::vector<Eigen::Vector2d> floater_rectangle(const TriMesh& mesh, const std::array<std::vector<int>, 4>& sides,
                                               const std::array<std::vector<double>, 4>& side_arcs,
                                               const std::vector<std::array<double, 3>>& face_lengths,
                                               double width, double height, const std::string& what);

// floater_rectangle in the flat CETM metric `lengths` (per edge of `topology`): where Newton
// converged but left triangles that break the triangle inequality, so no layout by unfolding
// exists, these weights reproduce the flat metric's angles everywhere else (its sides are straight)
// and stay positive, so the map is still bijective and nearly conformal away from those triangles.
// Width and height are the means of opposite sides' lengths.
std::vector<Eigen::Vector2d> metric_floater_rectangle(const TriMesh& mesh, const EdgeTopology& topology,
                                                      const std::array<std::vector<int>, 4>& sides,
                                                      const std::vector<double>& lengths);

// A bijective map onto the width x height rectangle that does not squeeze: each side's vertices
// (sides[k] from corner k to corner k+1, corners at (0,0), (W,0), (W,H), (0,H)) spaced by surface
// arc length along it, the interior by Floater's mean-value weights. A conformal map shrinks a
// narrow peninsula exponentially in its length over width; this keeps it about as wide as its
// boundary is long, at the price of area and angle distortion the OT then corrects in area.
// Bijective when no interior edge joins two vertices of one side (the rectangle refinement's
// chord splits ensure it); SolverError if the factorisation fails.
std::vector<Eigen::Vector2d> arc_length_floater_rectangle(const TriMesh& mesh,
                                                          const std::array<std::vector<int>, 4>& sides,
                                                          double width, double height);

}  // namespace otquad::conformal_detail
