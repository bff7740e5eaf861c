// otquad ot --dump PROBLEM.txt MESH --spec SPEC.json
#include <algorithm>
#include <cstdio>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/mesh_input.h"
#include "cli/spec_input.h"
#include "core/ot/ot_problem_io.h"
#include "core/pipeline/pipeline.h"

namespace otquad::cli {

int ot_command(const Args& args) {
  const ParsedArgs a(args, {"--dump", "--spec"}, {});
  const std::string mesh_path = a.only_positional("mesh file");
  const std::string dump = a.required("--dump");
  const PolygonSoup soup = read_valid_disk(mesh_path);
  const PipelineSpec spec = a.value("--spec") ? read_spec(*a.value("--spec"), soup) : PipelineSpec{};
  const PreparedProblem prepared = prepare_ot_problem(soup, spec);
  write_ot_problem(prepared.problem, dump);
  const auto [lo, hi] = std::minmax_element(prepared.problem.masses.begin(), prepared.problem.masses.end());
  const Box2& bounds = prepared.problem.domain.bounds();
  std::printf("%s: %zu points, %s domain [%g, %g] x [%g, %g], mass ratio %.3g (%s layout, conformal path %s)\n",
              dump.c_str(), prepared.problem.points.size(), prepared.problem.domain.is_box() ? "box" : "polygon",
              bounds.lo.x(), bounds.hi.x(), bounds.lo.y(), bounds.hi.y(), *hi / *lo, prepared.layout.c_str(),
              prepared.conformal_path.c_str());
  return 0;
}

}  // namespace otquad::cli
