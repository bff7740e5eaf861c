#pragma once
// An O-grid quad template on the unit disk: a central (bowed) square block of n x n cells and four
// surrounding blocks of n cells along by m cells radially, nodes shared between blocks. Every
// boundary node is in two quads (no boundary corner), the four square corners are interior
// vertices of valence 3, all other interior vertices have valence 4. All cells have (nearly)
// equal area, so with a uniform OT source the promise "surface quad area proportional to 1/rho"
// holds as for the rectangle's grid.
#include <array>
#include <vector>

#include <Eigen/Core>

namespace otquad {

struct OGridTemplate {
  int n = 0, m = 0;
  double half_side = 0;                   // the central block's corners are (+-half_side, +-half_side)
  double cell_area = 0;                   // the common target area of every cell
  std::vector<Eigen::Vector2d> nodes;     // (n + 1)^2 + 4 n m
  std::vector<std::array<int, 4>> quads;  // counter-clockwise; n^2 central ones first
  // Nodes on the unit circle (|node| = 1 to rounding), counter-clockwise, starting at angle
  // -pi/4 + rotation.
  std::vector<int> boundary_nodes;        // 4 n
  std::array<int, 4> valence3_nodes{};    // the square's corners, counter-clockwise from (s, -s) turned
  double rotation = 0;                    // radians, counter-clockwise about the centre (rotate_ogrid)
};

// (n, m) for about `target_count` cells (n^2 + 4 n m), with outer cells as square as the
// template allows (their mean width about their mean radial height). n >= 1, m >= 1.
std::array<int, 2> ogrid_resolution(int target_count);

// Shapes of about `target_count` cells: ogrid_resolution's first, then smaller central blocks
// (5/6, 2/3, 5/9 and 4/9 of its n, duplicates dropped) with more ring layers. Why: a smaller
// square leaves the rings more of the disk, and on scans whose protrusions the conformal map
// squeezes, the equal-area chart's stretch suits thinner ring cells there (aphrodite_56k uniform,
// 4000 quads, quads outside the gates: n = 36 / 30 / 24 / 20 / 16: 640 / 521 / 458 / 466 / 488;
// cowhead_15k's default stays best: 354 / 416 / 482 / 498 / 535).
std::vector<std::array<int, 2>> ogrid_shapes(int target_count);

struct OGridOptions {
  // Central block sides bowed outward: each side's midpoint moves out by bulge * half_side. 0 is a
  // straight square (corner angles 90/135/135); the default tan(15 deg) / 2 turns each side by
  // 15 degrees at the corners, for about 120/120/120.
  double bulge = 0.13397459621556135;
};

// Ring layers per cell along the square at least, so the square's corners lie inside the circle.
inline constexpr double kOGridMinRingRatio = 0.15;

// Whether make_ogrid takes n x m: n >= 1, m >= 1 and m >= kOGridMinRingRatio n.
bool is_ogrid_shape(int n, int m);

// Throws InputError("bad-resolution") unless is_ogrid_shape(n, m), InputError("bad-ogrid-options") for a bulge
// outside [0, 0.3]; SolverError("ogrid") when the area equalisation does not
// reach cell areas within 1 % or leaves a cell inverted (not seen: areas match to 1e-9 for every
// n tested, 1..182). Cost: a few sparse factorisations of a quarter-size system (the rotation
// symmetry); bench_quad measured 15 ms for 20k cells and 0.18 s for 100k (load average 5-9 on
// the shared 2-core machine; 2-3 s for 100k under load 14, where the full system took 20-25 s).
OGridTemplate make_ogrid(int n, int m, const OGridOptions& options = {});

// The template turned by `radians` about the centre: the same cells (areas, topology, ids), so
// any turn keeps the density promise. The 4-fold symmetry makes turns a quarter turn apart equal.
OGridTemplate rotate_ogrid(const OGridTemplate& grid, double radians);

// Polygon areas of the template's quads (same order as quads).
std::vector<double> ogrid_cell_areas(const OGridTemplate& grid);

}  // namespace otquad
