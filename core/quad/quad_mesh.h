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
  int nodes_outside = 0;   // nodes no triangle contained (snapped to the nearest triangle)
  double seconds = 0;
};

// The regular nx x ny grid on `domain`, pulled back through the piecewise-linear inverse of `uv`
// (a bijective map of `mesh` onto `domain` whose boundary covers the domain's boundary, with
// sides[k] the boundary vertices on side k from corner k to corner k+1). Border nodes are placed
// on the surface's boundary polyline, corner nodes on the corner vertices.
QuadMesh pull_back_grid(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv,
                        const Box2& domain, const std::array<std::vector<int>, 4>& sides, int nx,
                        int ny, PullbackStats* stats = nullptr);

struct QuadQuality {
  Summary scaled_jacobian;    // per quad: min over the 4 corners of the normalised Jacobian
  long non_positive_jacobian = 0;
  Summary min_angle_deg, max_angle_deg;  // per quad
  Summary edge_ratio;         // per quad: longest / shortest edge
  Summary warp_deg;           // per quad: angle between the normals of its two triangle splits
  int worst_quad = -1;        // lowest scaled Jacobian
};

QuadQuality measure_quad_quality(const QuadMesh& quads);

// Writes by extension: .obj, .vtk (legacy ASCII), .msh (Gmsh 2.2 ASCII), .inp (Abaqus, S4).
// Throws InputError("unsupported-format") for another extension.
void write_quad_mesh(const std::string& path, const QuadMesh& quads);
bool is_supported_quad_output(const std::string& path);

}  // namespace otquad
