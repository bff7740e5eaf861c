#pragma once
// After OT the vertices sit at their power-cell centroids, so boundary vertices end up about half
// a cell inside the domain. These put the parameterisation back into a boundary-conforming,
// untangled state before the grid is pulled back (algorithm notes B.5).
#include <array>
#include <functional>
#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/common/box2.h"
#include "core/mesh/tri_mesh.h"

namespace otquad {

// Corners onto the domain corners, side vertices onto their sides in strictly monotone order,
// interior vertices clamped into the domain. sides[k] runs from corner k to corner k+1.
void snap_to_domain_boundary(std::vector<Eigen::Vector2d>& uv, const Box2& domain,
                             const std::array<std::vector<int>, 4>& sides);

// The disk's version: boundary vertices (`boundary`, counter-clockwise loop order) radially onto
// the circle with strictly increasing angle (the first keeps its angle), other vertices pulled
// inside the circle.
void snap_to_circle(std::vector<Eigen::Vector2d>& uv, const std::vector<int>& boundary,
                    const Eigen::Vector2d& center, double radius);

// Where boundary vertices crowd on the circle (an angular gap below min_gap_share of the mean
// 2 pi / #boundary), the gaps around them are evened out over the smallest window that gives
// each at least that; vertices beside no such window keep their place. Expects the loop in order
// (snap_to_circle).
void spread_crowded_on_circle(std::vector<Eigen::Vector2d>& uv, const std::vector<int>& boundary,
                              const Eigen::Vector2d& center, double radius, double min_gap_share);

struct UntangleResult {
  int inverted_before = 0;  // faces not strictly counter-clockwise, checked exactly
  int inverted_after = 0;
  int rounds = 0;
};

// How a boundary vertex may move when interior moves alone cannot untangle: `chord_point` lies on
// the segment between its two boundary neighbours; the answer is that point put back on the
// domain's boundary, or nullopt when the vertex must stay where it is (a rectangle corner).
using BoundarySlide = std::function<std::optional<Eigen::Vector2d>(int v, const Eigen::Vector2d& chord_point)>;

// Moves interior vertices of inverted faces towards the centroid of their one-ring, a few rounds,
// re-checking exactly; boundary vertices stay. `is_boundary` per vertex. When inverted faces
// remain and `slide` is given, their boundary vertices may then slide between their boundary
// neighbours (through `slide`), alternating with more interior rounds.
UntangleResult untangle(const TriMesh& mesh, const std::vector<char>& is_boundary,
                        std::vector<Eigen::Vector2d>& uv, int max_rounds = 100,
                        const BoundarySlide& slide = {});

struct ReembedResult {
  int vertices = 0;        // interior vertices re-solved (0 when nothing was inverted)
  int rings = 0;           // vertex rings around the inverted faces they came from
  int inverted_after = 0;  // faces not strictly counter-clockwise afterwards, checked exactly
};

// The last resort when untangling leaves inverted faces: the interior vertices within r rings
// of them are re-solved with Floater's mean-value weights of the surface, all others held, for
// r = 2, 4, 8, ... until no face is inverted, at last over the whole interior, which with the
// boundary in order on a convex domain is Floater's embedding (bijective, Floater 2003); the
// smallest r that works is kept. When none does within max_vertices moved vertices and
// `spread_boundary` is given, it runs and the rings are tried again: it may move boundary vertices
// along the boundary where they crowd (spread_crowded_on_circle), since Floater's theorem holds in
// exact arithmetic only and near-coincident boundary vertices leave triangles of rounding-size
// area. The vertices it moves lose their OT positions, so their area follows rho only as far as
// the stretch repair after it restores. uv is left unchanged (and inverted_after > 0) when no
// attempt untangles within max_vertices.
ReembedResult reembed_around_inverted(const TriMesh& mesh, const std::vector<char>& is_boundary,
                                      std::vector<Eigen::Vector2d>& uv,
                                      const std::function<void(std::vector<Eigen::Vector2d>&)>& spread_boundary = {},
                                      int max_vertices = std::numeric_limits<int>::max());

struct StretchRepairOptions {
  // A triangle is repaired when its symmetric Dirichlet distortion against its target shape (the
  // surface triangle scaled to the uv area rho asks for), normalised to 1 at an exact match, is
  // above this.
  double max_distortion = 8;
  int rings = 2;     // vertex rings around the distorted triangles that may move
  int sweeps = 30;   // at most this many Gauss-Seidel sweeps of per-vertex Newton steps
};

struct StretchRepairResult {
  int distorted_before = 0;  // triangles above max_distortion
  int distorted_after = 0;
  int vertices_moved = 0;
  double worst_before = 0;   // largest distortion (inf for a non-positive triangle)
  double worst_after = 0;
};

// Locally injective repair of an untangled parameterisation where it is nearly degenerate (uv
// triangles of almost no area, or stretched thin, under which one grid cell spans a long surface
// stretch and its quad folds): interior vertices near such triangles minimise the symmetric
// Dirichlet energy of their triangles against their target shapes, each step line-searched to
// keep every triangle strictly positive, so the map stays injective and its stretch drops.
// Boundary vertices stay. `rho` per vertex: the target uv area of a triangle is its surface area
// times its mean rho, scaled so the targets sum to the uv area. If rounding leaves a triangle
// not strictly positive (exact check), uv is left unchanged.
StretchRepairResult repair_stretch(const TriMesh& mesh, const std::vector<char>& is_boundary,
                                   const std::vector<double>& rho, std::vector<Eigen::Vector2d>& uv,
                                   const StretchRepairOptions& options = {});

}  // namespace otquad
