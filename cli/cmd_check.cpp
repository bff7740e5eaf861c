// otquad check MESH [--json]: the validation report of a mesh file.
#include <cstdio>
#include <string>

#include "cli/args.h"
#include "cli/commands.h"
#include "codec/validation_json.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"

namespace otquad::cli {

namespace {

std::string ids(const char* what, const std::vector<int>& list, long count) {
  if (list.empty()) return "";
  std::string s = std::string(" [") + what + " ";
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (i) s += ',';
    s += std::to_string(list[i]);
  }
  if (count > static_cast<long>(list.size())) s += ",...";
  return s + "]";
}

void print_human(const std::string& path, const ValidationReport& r) {
  std::printf("%s: %s\n", path.c_str(), r.is_valid_disk() ? "valid topological disk" : "NOT a valid topological disk");
  std::printf("  %d vertices (%d referenced), %d faces, %d component(s), %d boundary loop(s), Euler characteristic %d",
              r.num_vertices, r.referenced_vertices, r.num_faces, r.components, r.boundary_loops,
              r.euler_characteristic);
  if (r.genus) std::printf(", genus %d", *r.genus);
  std::printf("\n");
  for (const ValidationIssue& issue : r.issues) {
    // The listed ids are 0-based, as in the report and the JSON.
    std::printf("  %s %s: %s%s%s\n", issue.severity == Severity::error ? "error" : "warning", issue.code.c_str(),
                issue.message.c_str(), ids("vertices", issue.vertices, issue.count).c_str(),
                ids("faces", issue.faces, issue.count).c_str());
  }
}

}  // namespace

int check_command(const Args& args) {
  const ParsedArgs parsed(args, {}, {"--json"});
  const std::string& path = parsed.only_positional("mesh file");
  const ValidationReport report = validate_mesh(read_polygon_soup(path));  // InputError -> main: exit 1
  if (parsed.has("--json"))
    std::printf("%s\n", codec::to_json(report).dump(2).c_str());
  else
    print_human(path, report);
  return report.is_valid_disk() ? 0 : 1;
}

}  // namespace otquad::cli
