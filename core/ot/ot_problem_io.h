#pragma once
// The bare OT problem as text, so other solvers can be run on the very same problem:
//   line 1:      x0 y0 x1 y1        (the domain rectangle, lo then hi)
//   or:          polygon N          (a convex polygon domain, followed by its N >= 3 vertices
//                x y                 counter-clockwise, one per line)
//   then per point: x y mass        (one line each; blank lines are ignored)
// Written by `otquad ot --dump`, read by `otquad ot-solve`.
#include <string>
#include <string_view>

#include "core/ot/semi_discrete_ot.h"

namespace otquad {

// Throws InputError "io-error" when the file cannot be read, "parse-error" naming the file and
// line for a malformed line, "ot-bad-domain" naming the line of the first polygon vertex where
// the polygon is not convex and counter-clockwise. Does not validate the points and masses
// (solve_semi_discrete_ot does).
OtProblem read_ot_problem(const std::string& path);

// The same from text in memory; `name` is used in error messages.
OtProblem parse_ot_problem(std::string_view text, const std::string& name);

// Shortest round-trip decimal form of every number. Throws InputError "io-error".
void write_ot_problem(const OtProblem& problem, const std::string& path);
std::string format_ot_problem(const OtProblem& problem);

}  // namespace otquad
