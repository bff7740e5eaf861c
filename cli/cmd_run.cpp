// otquad run MESH --spec SPEC.json -o OUT.{obj,vtk,msh,inp} [--report R.json] [--trace T.json]
//            [--svg DIR] [--snapshots K] [--quiet]
#include <cstdio>
#include <filesystem>

#include "cli/args.h"
#include "cli/commands.h"
#include "cli/json_file.h"
#include "cli/mesh_input.h"
#include "cli/spec_input.h"
#include "codec/report_json.h"
#include "core/common/errors.h"
#include "core/common/timer.h"
#include "core/pipeline/pipeline.h"
#include "core/quad/quad_mesh.h"
#include "render/svg.h"

namespace otquad::cli {
namespace {

// OUT.obj -> OUT_iter007.obj: snapshots sit next to the result, in the same format.
std::string snapshot_path(const std::string& output, int iteration) {
  const std::filesystem::path p(output);
  char suffix[32];
  std::snprintf(suffix, sizeof suffix, "_iter%03d", iteration);
  return (p.parent_path() / (p.stem().string() + suffix + p.extension().string())).string();
}

void write_text_file(const std::filesystem::path& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || std::fwrite(text.data(), 1, text.size(), f) != text.size() || std::fclose(f) != 0)
    throw InputError("io-error", "cannot write " + path.string());
}

// DIR/domain.svg (parameter domain, rho and the quad grid) and DIR/convergence.svg (OT trace).
void write_pictures(const std::string& dir, const PipelineResult& result) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError("io-error", "cannot create " + dir + ": " + ec.message());
  write_text_file(std::filesystem::path(dir) / "domain.svg",
                  domain_svg(result.report.domain, result.quads, result.uv, result.mesh.faces, result.rho));
  write_text_file(std::filesystem::path(dir) / "convergence.svg", convergence_svg(result.trace.ot));
}

ProgressSink stderr_progress(bool quiet) {
  if (quiet) return {};
  return [](const ProgressEvent& e) {
    if (e.iteration > 0)
      std::fprintf(stderr, "  %-9s iteration %3d  error %.3e\n", e.stage.c_str(), e.iteration, e.error);
    else
      std::fprintf(stderr, "  %s\n", e.stage.c_str());
  };
}

}  // namespace

int run_command(const Args& args) {
  const ParsedArgs a(args, {"--spec", "-o", "--report", "--trace", "--svg", "--snapshots"}, {"--quiet", "--strict"});
  const std::string mesh_path = a.only_positional("mesh file");
  const std::string output = a.required("-o");
  if (!is_supported_quad_output(output))
    throw UsageError{"output " + output + " must end in .obj, .vtk, .msh or .inp"};
  int snapshot_every = 0;
  if (auto k = a.value("--snapshots")) {
    try {
      snapshot_every = std::stoi(*k);
    } catch (const std::exception&) {
      snapshot_every = 0;
    }
    if (snapshot_every <= 0) throw UsageError{"--snapshots needs a positive integer, got " + *k};
  }

  if (const auto parent = std::filesystem::path(output).parent_path(); !parent.empty())
    std::filesystem::create_directories(parent);
  double load = 0, check = 0;
  const PolygonSoup soup = read_valid_disk(mesh_path, &load, &check);
  const PipelineSpec spec = a.value("--spec") ? read_spec(*a.value("--spec"), soup) : PipelineSpec{};

  SnapshotRequest snapshots;
  snapshots.every = snapshot_every;
  snapshots.write = [&](int iteration, const QuadMesh& quads) { write_quad_mesh(snapshot_path(output, iteration), quads); };

  PipelineResult result = run_pipeline(soup, spec, stderr_progress(a.has("--quiet")), {}, snapshots);
  Timer write;
  write_quad_mesh(output, result.quads);
  result.report.seconds.load = load;
  result.report.seconds.write = write.seconds();
  result.report.seconds.total += load + result.report.seconds.write;
  if (auto path = a.value("--report")) write_json_file(*path, codec::to_json(result.report));
  if (auto path = a.value("--trace")) write_json_file(*path, codec::to_json(result.trace));
  if (auto dir = a.value("--svg")) write_pictures(*dir, result);

  const auto& r = result.report;
  char shape[96];
  if (r.layout == "ogrid")
    std::snprintf(shape, sizeof shape, "O-grid n %d, m %d", r.ogrid_n, r.ogrid_m);
  else
    std::snprintf(shape, sizeof shape, "%d x %d grid", r.nx, r.ny);
  std::printf("%s: %s layout (%s), %d quads, %d nodes; OT on %d points%s, %d iterations (error %.2e); density "
              "slope %.3f (R^2 %.3f); min scaled Jacobian %.3f, corner angles %.0f-%.0f deg; %.2f s\n",
              output.c_str(), r.layout.c_str(), shape, r.num_quads, r.num_nodes, r.ot_points,
              r.ot_resolution == "coarse" ? " (coarse)" : "", r.ot_iterations, r.ot_final_max_rel_error,
              r.density_fidelity.slope, r.density_fidelity.r_squared,
              r.quality.scaled_jacobian.min, r.quality.min_angle_deg.min, r.quality.max_angle_deg.max, r.seconds.total);
  for (const std::string& warning : r.warnings) std::fprintf(stderr, "otquad run: warning: %s\n", warning.c_str());
  // A batch pipeline that must not pass an invalid element on asks for --strict: the mesh and
  // report are still written, for a person to look at.
  if (a.has("--strict") && r.quality.non_positive_jacobian > 0) {
    std::fprintf(stderr, "otquad run: --strict: %ld folded quad(s) in %s, exit 2\n", r.quality.non_positive_jacobian,
                 output.c_str());
    return 2;
  }
  return 0;
}

}  // namespace otquad::cli
