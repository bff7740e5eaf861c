// otquad conformal MESH -o OUT.obj [--corners a,b,c,d] [--report R.json]: the conformal map onto a
// rectangle, written as the input mesh with per-vertex texture coordinates.
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "cli/args.h"
#include "cli/commands.h"
#include "codec/report_json.h"
#include "core/common/errors.h"
#include "core/conformal/rectangle_map.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"

namespace otquad::cli {

namespace {

constexpr const char* kHelp = R"(usage: otquad conformal MESH -o OUT.obj [--corners a,b,c,d] [--report R.json]

Maps a topological-disk triangle mesh conformally onto a W x H rectangle (W/H is the conformal
modulus for the four corners) and writes OUT.obj: the mesh with the rectangle coordinates as one
`vt` per vertex and faces `f a/a b/b c/c`.

  -o OUT.obj          output mesh; vertices in input order first, then any vertices added by
                      splitting (boundary ears, same-side chords, triangles flat in the metric),
                      faces in input order with split faces' second halves appended
  --corners a,b,c,d   0-based ids of four boundary vertices in boundary loop order (the surface on
                      the left, i.e. counter-clockwise seen from the side the faces are oriented
                      towards); corner a maps to (0,0), b to (W,0), c to (W,H), d to (0,H).
                      Default: chosen automatically (sharp boundary turns, else quarters of
                      harmonic measure seen from the centre)
  --report R.json     the map's report (path, modulus, iterations, distortion, timing)

exit codes: 0 done, 1 bad input (mesh, corners, options), 2 solver failure
)";

std::array<int, 4> parse_corners(const std::string& text) {
  std::array<int, 4> corners{};
  size_t start = 0;
  for (int k = 0; k < 4; ++k) {
    const size_t comma = text.find(',', start);
    const bool last = k == 3;
    if (last != (comma == std::string::npos))
      throw UsageError{"--corners needs four comma-separated vertex ids, got '" + text + "'"};
    const std::string item = text.substr(start, last ? std::string::npos : comma - start);
    size_t used = 0;
    try {
      corners[k] = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size()) throw UsageError{"--corners: '" + item + "' is not a vertex id"};
    start = comma + 1;
  }
  return corners;
}

std::string first_errors(const ValidationReport& report) {
  std::string s;
  for (const ValidationIssue& issue : report.issues) {
    if (issue.severity != Severity::error) continue;
    if (!s.empty()) s += "; ";
    s += issue.code + ": " + issue.message;
  }
  return s;
}

}  // namespace

int conformal_command(const Args& args) {
  for (const std::string& a : args)
    if (a == "--help" || a == "-h") {
      std::fputs(kHelp, stdout);
      return 0;
    }
  const ParsedArgs parsed(args, {"-o", "--corners", "--report"}, {});
  const std::string& mesh_path = parsed.only_positional("mesh file");
  const std::string out_path = parsed.required("-o");
  ConformalOptions options;
  if (auto c = parsed.value("--corners")) options.corners = parse_corners(*c);

  const PolygonSoup soup = read_polygon_soup(mesh_path);
  const ValidationReport validation = validate_mesh(soup);
  if (!validation.is_valid_disk()) {
    // The first rule code is the error code; the message lists every broken rule.
    std::string code;
    for (const ValidationIssue& issue : validation.issues)
      if (issue.severity == Severity::error && code.empty()) code = issue.code;
    throw InputError(code, mesh_path + " is not a valid topological disk: " + first_errors(validation));
  }
  std::vector<int> input_vertex;
  const TriMesh mesh = to_tri_mesh(soup, &input_vertex);
  // Corner ids are given in the file's numbering; unreferenced vertices are dropped by to_tri_mesh.
  if (options.corners) {
    std::vector<int> to_mesh(soup.num_vertices(), -1);
    for (size_t i = 0; i < input_vertex.size(); ++i) to_mesh[input_vertex[i]] = static_cast<int>(i);
    for (int& c : *options.corners) {
      if (c < 0 || c >= soup.num_vertices())
        throw InputError("invalid-corners", "corner vertex " + std::to_string(c) + " does not exist (the mesh has " +
                                                std::to_string(soup.num_vertices()) + " vertices)");
      if (to_mesh[c] < 0)
        throw InputError("invalid-corners", "corner vertex " + std::to_string(c) + " is not used by any face");
      c = to_mesh[c];
    }
  }
  if (static_cast<int>(input_vertex.size()) != soup.num_vertices())
    std::fprintf(stderr, "otquad conformal: warning: %d unreferenced vertices dropped from the output\n",
                 soup.num_vertices() - static_cast<int>(input_vertex.size()));

  RectangleMap map = map_to_rectangle(mesh, options);
  for (int& c : map.report.corners) c = input_vertex[c];  // in the file's numbering
  write_obj_with_uv(out_path, map.mesh, map.uv);
  if (auto report_path = parsed.value("--report")) {
    nlohmann::json json = codec::to_json(map.report);
    std::ofstream out(*report_path);
    out << json.dump(2) << '\n';
    if (!out) throw InputError("write-error", *report_path + ": cannot write the report");
  }
  std::printf("%s: %s, %s corners, W/H = %.6g, %d Newton iterations, max angle error %.2g, %d ear(s) + %d "
              "chord(s) + %d flat triangle(s) split, %.2f s\n",
              out_path.c_str(), map.report.path.c_str(), map.report.corner_method.c_str(), map.report.modulus,
              map.report.iterations, map.report.max_angle_error, map.report.split_ears, map.report.split_chords,
              map.report.split_flat, map.report.seconds);
  if (!map.report.fallback_reason.empty())
    std::printf("  fallback because %s\n", map.report.fallback_reason.c_str());
  return 0;
}

}  // namespace otquad::cli
