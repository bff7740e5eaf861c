// otquad: density-controlled quad meshing from the command line.
#include <cstdio>
#include <exception>
#include <map>
#include <string>

#include "app/process_memory.h"
#include "cli/args.h"
#include "cli/commands.h"
#include "core/common/errors.h"

namespace {

constexpr const char* kUsage = R"(usage: otquad COMMAND [options]

commands:
  check MESH [--json]
      validate a mesh as a topological disk; exit 0 valid, 1 not
  conformal MESH -o OUT.obj [--corners a,b,c,d] [--report R.json]
      conformal map onto a rectangle, written as per-vertex texture coordinates
  run MESH --spec SPEC.json -o OUT.{obj,vtk,msh,inp} [--report R.json] [--trace T.json]
          [--svg DIR] [--snapshots K] [--quiet] [--strict]
      the whole pipeline: conformal map, optimal transport, quad mesh (the spec's "layout"
      picks the rectangle grid or the disk O-grid); problems the mesh still has are printed
      as warnings; --strict exits 2 when a quad is folded (the mesh is written all the same)
  ot --dump PROBLEM.txt MESH --spec SPEC.json
      write the bare OT problem (the domain: "x0 y0 x1 y1" for the rectangle layout, or
      "polygon N" and N vertex lines for the O-grid's disk; then "x y mass" per point)
  ot-solve PROBLEM.txt [--trace T.json]
      solve an OT problem written by "ot --dump"

mesh formats: .obj .off .ply .stl, each optionally gzip-compressed (.obj.gz)
exit codes: 0 done, 1 bad input, 2 solver failure
)";

}  // namespace

int main(int argc, char** argv) {
  otquad::app::configure_process_memory(argv);
  using namespace otquad::cli;
  const std::map<std::string, int (*)(const Args&)> commands = {
      {"check", check_command}, {"conformal", conformal_command}, {"run", run_command},
      {"ot", ot_command},       {"ot-solve", ot_solve_command},
  };
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 1 : 0;
  }
  const auto it = commands.find(argv[1]);
  if (it == commands.end()) {
    std::fprintf(stderr, "otquad: unknown command '%s'\n\n%s", argv[1], kUsage);
    return 1;
  }
  try {
    return it->second(Args(argv + 2, argv + argc));
  } catch (const UsageError& e) {
    std::fprintf(stderr, "otquad %s: %s (see otquad --help)\n", argv[1], e.message.c_str());
    return 1;
  } catch (const otquad::InputError& e) {
    std::fprintf(stderr, "otquad %s: %s: %s\n", argv[1], e.code().c_str(), e.what());
    return 1;
  } catch (const otquad::SolverError& e) {
    std::fprintf(stderr, "otquad %s: %s stage failed: %s\n", argv[1], e.stage().c_str(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "otquad %s: internal error: %s\n", argv[1], e.what());
    return 2;
  }
}
