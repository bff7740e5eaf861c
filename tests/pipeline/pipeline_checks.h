#pragma once
// What every pipeline result must satisfy, shared by the pipeline test programs.
#include <vector>

#include "core/pipeline/pipeline.h"
#include "tests/support/landmarks.h"

namespace otquad::testing {

// A spec with a nose bump of `amplitude` (0: uniform rho) and about `quads` quads.
PipelineSpec bump_spec(const PolygonSoup& soup, double amplitude, int quads);

// OT converged within tolerance, no inverted parameter triangle (exact check), a structured,
// manifold, boundary-conforming grid (quad orientation checked when `check_orientation`).
void check_result(const PipelineResult& r, const PipelineSpec& spec, bool check_orientation);

// The O-grid's counterpart: OT converged within tolerance, no inverted parameter triangle, and the
// smoothed grid passing check_ogrid_pullback with `min_agreeing` (tests/quad/ogrid_pullback_checks.h).
// Returns the quads' quality.
QuadQuality check_ogrid_result(const PipelineResult& r, const PipelineSpec& spec, double min_agreeing);

// Quads with scaled Jacobian <= 0 that are not one of the grid's four corner quads. On smooth
// boundaries a rectangle corner quad inherits the boundary's angle at the corner vertex (near
// 180 degrees), which only the corner choice or the O-grid layout can fix.
std::vector<int> bad_quads_off_corners(const PipelineResult& r);

}  // namespace otquad::testing
