#pragma once
// Checks of pull_back_ogrid's promises, shared by the bundled-face and shared-mesh tests.
#include <vector>

#include <Eigen/Core>

#include "core/mesh/tri_mesh.h"
#include "core/quad/ogrid.h"
#include "core/quad/quad_mesh.h"

namespace otquad::testing {

// Structure (valences: 4 valence-3 nodes, other interior 4, every boundary node in two quads;
// consistent orientation), interior nodes interpolated in their triangles, boundary nodes on the
// boundary polyline, params = radius * template, and at least the fraction `min_agreeing` of the
// quads with normals agreeing with the surface normals under their nodes. `params_moved` (after the
// smoothing pass): params only inside the disk, not at the template's nodes. Returns the quality.
QuadQuality check_ogrid_pullback(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv,
                                 const std::vector<int>& boundary, const OGridTemplate& g, const QuadMesh& q,
                                 double radius = 1.0, double min_agreeing = 1.0, bool params_moved = false);

}  // namespace otquad::testing
