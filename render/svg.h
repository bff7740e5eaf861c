#pragma once
// SVG pictures of a run, built as plain strings (no dependencies): the parameter domain with
// the density and the quad grid, and the OT convergence trace.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/common/box2.h"
#include "core/ot/semi_discrete_ot.h"
#include "core/quad/quad_mesh.h"

namespace otquad {

// Above this many triangles the density is drawn as a raster of small rectangles (sampled at
// their centres) instead of one polygon per triangle, so the file stays a few MB at most.
inline constexpr int kSvgMaxTrianglePolygons = 50000;

// The parameter rectangle `domain` (y up, about 800 px wide or 600 px high) with the triangles
// (`faces` over `uv`, #V) coloured by `rho_per_vertex` (#V; viridis, on a log scale when
// max/min > 10; the legend gives min and max), and the quad grid drawn over it from
// `quads.params` (skipped when `quads` has no params). Polygons are in `<g id="density">` with
// one `<polygon>` per triangle (or `<rect>` runs in raster mode); the grid is one
// `<path class="quad-grid">`. Throws InputError("bad-render-input") if the sizes disagree or a
// face refers to a missing vertex.
std::string domain_svg(const Box2& domain, const QuadMesh& quads,
                       const std::vector<Eigen::Vector2d>& uv,
                       const std::vector<std::array<int, 3>>& faces,
                       const std::vector<double>& rho_per_vertex);

// Max relative error and L1 relative error of each Newton iteration on a log axis (left), the
// accepted step length alpha on a linear 0..1 axis (right), against the iteration number.
// Three `<path class="series ...">` elements (max-rel, l1, step) plus one `<circle>` per step;
// an empty trace gives a small SVG saying so.
std::string convergence_svg(const std::vector<OtIteration>& trace);

}  // namespace otquad
