#pragma once
// Landmarks on face scans for tests and benchmarks (not part of the product).
#include "core/density/density.h"
#include "core/mesh/tri_mesh.h"

namespace otquad::testing {

// The vertex farthest from the best-fit plane of the boundary loop, on the side the surface
// bulges to: the nose tip on a face scan. Input numbering.
int protruding_vertex(const PolygonSoup& soup);

// Diagonal of the bounding box.
double bounding_diagonal(const PolygonSoup& soup);

// A Gaussian bump at protruding_vertex with sigma = 8% of the bounding diagonal.
GaussianBump nose_bump(const PolygonSoup& soup, double amplitude);

}  // namespace otquad::testing
