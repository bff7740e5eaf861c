#pragma once
// What a finished run must tell its caller in words, not only in numbers: a written quad mesh
// that is not valid everywhere, a density that does not follow rho, or a map that fell back.
// Each warning names the problem and where it is, so a batch pipeline can log it and a person
// can find the element.
#include <string>
#include <vector>

#include "core/pipeline/pipeline.h"

namespace otquad {

// One sentence per problem the report shows (empty for a mesh that is valid everywhere, follows
// rho and came from a converged conformal map and OT): folded quads (with the worst one's id and
// position), quads outside the element-quality gates, a density slope or R^2 outside the promise
// (-1 +/- 0.1, R^2 >= 0.9; only when rho is not constant), triangles left inverted, and a
// conformal map that fell back or trimmed the boundary. (An OT that stops short of its tolerance
// throws instead.)
std::vector<std::string> report_warnings(const PipelineReport& report);

}  // namespace otquad
