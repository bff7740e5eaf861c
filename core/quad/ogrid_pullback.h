#pragma once
// Pull-back of an O-grid template (ogrid.h) through a disk parameterisation onto the surface.
#include <vector>

#include <Eigen/Core>

#include "core/mesh/tri_mesh.h"
#include "core/quad/ogrid.h"
#include "core/quad/param_locator.h"
#include "core/quad/quad_mesh.h"

namespace otquad {

// `uv` maps `mesh` bijectively onto the disk of `radius` about the origin, with `boundary` the
// boundary vertices in loop order, on the circle with strictly increasing angle (counter-clockwise,
// winding once; DiskMap::boundary and DiskMap::uv satisfy this, any start vertex).
//  - Interior template nodes at radius * node are located with ParamLocator (deepest triangle,
//    ties: lowest id; a node no triangle holds takes the nearest one, clamped) and interpolated.
//  - Boundary template nodes (on the circle at angle theta) go on the surface boundary polyline,
//    interpolated linearly in angle between the two boundary vertices whose uv angles bracket
//    theta, so they lie exactly on the surface's boundary; node_triangle is the triangle holding
//    the matching point of the uv chord.
//  - params = radius * template nodes; quads are the template's (counter-clockwise in uv), reversed
//    if most uv triangles are clockwise, so they are oriented like the input surface. nx = ny = 0.
// Throws InputError: "bad-radius", "bad-template" (indices out of range, boundary nodes off the
// unit circle, non-finite nodes), the ParamLocator's "uv-size", "uv-not-finite", "empty-mesh",
// "bad-face-index", and "bad-boundary" (fewer than 3 vertices, out of range), "boundary-off-circle"
// (|uv| differs from radius by more than 1e-9 radius), "boundary-order" (angles not strictly
// increasing, or not winding exactly once).
QuadMesh pull_back_ogrid(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv, const std::vector<int>& boundary,
                         const OGridTemplate& grid, double radius = 1.0, PullbackStats* stats = nullptr);

// The same through a locator already built on (mesh, uv), for many templates through one map:
// building it costs about as much as locating 4000 nodes (aphrodite_sub_221k: 0.05 s each).
QuadMesh pull_back_ogrid(const ParamLocator& locator, const std::vector<int>& boundary, const OGridTemplate& grid,
                         double radius = 1.0, PullbackStats* stats = nullptr);

}  // namespace otquad
