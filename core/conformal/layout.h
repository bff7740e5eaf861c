#pragma once
// From a flat metric (edge lengths) to planar positions, and from a near-rectangle to the exact one.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/conformal/disk_sides.h"
#include "core/mesh/topology.h"
#include "core/mesh/tri_mesh.h"

namespace otquad::conformal_detail {

// Lays the faces out one by one across shared edges, starting from the face deepest inside
// (most edge hops from the boundary) and taking the best-shaped triangles (largest minimum angle)
// first, so errors do not pile up through slivers. Each vertex is placed once, by the law of
// cosines in the first face that reaches it. Faces whose metric breaks the triangle inequality
// are laid out last and flat.
std::vector<Eigen::Vector2d> layout_from_lengths(const TriMesh& mesh, const EdgeTopology& topology,
                                                 const std::vector<double>& lengths);

struct RectangleFit {
  bool ok = false;
  std::string failure;  // e.g. "side 2 out of order at vertex 17"
  double width = 0, height = 0;
};

// Moves uv rigidly so corners[0] is at the origin and corners[1] on +x, sets W and H from the mean
// coordinates of the side vertices, scales so W * H = target_area, snaps every side's vertices onto
// their side (corners exactly at (0,0), (W,0), (W,H), (0,H)) and checks the order along each side.
RectangleFit fit_rectangle(std::vector<Eigen::Vector2d>& uv, const DiskSides& sides, double target_area);

}  // namespace otquad::conformal_detail
