#pragma once
// A correction of the pulled-back quad mesh towards the density promise itself: every quad's
// surface area times rho at the quad made equal (why in the .cpp).
#include <vector>

#include "core/quad/param_locator.h"
#include "core/quad/quad_mesh.h"
#include "core/quad/quad_smoothing.h"

namespace otquad {

// Measured at 4000 quads with the 9:1 bump on the 9 shared scans, both layouts, after the quality
// pass: 3 steps left 11 folded quads in all and a mean per-quad std of log(area x rho) of 0.112;
// 6 steps 20 and 0.110 (before equidistribution: 24 and 0.153). Every run met slope -1 +/- 0.1
// and R^2 >= 0.9 with either.
inline constexpr int kEquidistributionSteps = 3;

struct EquidistributionReport {
  int steps = 0;          // accepted steps
  double std_before = 0;  // std over quads of log(surface area x rho at the quad)
  double std_after = 0;
  double seconds = 0;
};

// Moves the nodes of `quads` in the parameter domain (`constraints`: free nodes anywhere, boundary
// nodes along the boundary through project, fixed nodes not at all) and re-maps the moved ones to
// the surface through `locator`, so the quads' surface area x rho (rho per vertex of the locator's
// mesh, averaged over the quad's nodes as in density_fidelity) comes closer to equal. A step is
// kept only when every quad stays strictly convex in the parameter domain and the std drops, so
// the result is never worse than the input by that measure. Throws InputError("rho-size") when rho
// does not fit the locator's mesh, InputError("params-size") when quads lacks a parameter or
// triangle per node, InputError("bad-quad-index") for a quad naming a missing node.
EquidistributionReport equidistribute_quads(QuadMesh& quads, const ParamLocator& locator,
                                            const std::vector<double>& rho, const NodeConstraints& constraints,
                                            int max_steps = kEquidistributionSteps);

}  // namespace otquad
