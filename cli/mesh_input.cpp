#include "cli/mesh_input.h"

#include <cstdio>

#include "core/common/errors.h"
#include "core/common/timer.h"
#include "core/mesh/mesh_io.h"

namespace otquad::cli {

PolygonSoup read_valid_disk(const std::string& path, double* seconds_load, double* seconds_check) {
  Timer load;
  PolygonSoup soup = read_polygon_soup(path);
  if (seconds_load) *seconds_load = load.seconds();
  Timer check;
  const ValidationReport report = validate_mesh(soup);
  if (seconds_check) *seconds_check = check.seconds();
  if (!report.is_valid_disk()) {
    std::string codes;
    for (const auto& issue : report.issues) {
      if (issue.severity != Severity::error) continue;
      std::fprintf(stderr, "  [%s] %s\n", issue.code.c_str(), issue.message.c_str());
      codes += (codes.empty() ? "" : ",") + issue.code;
    }
    throw InputError("invalid-mesh", path + " is not a valid topological disk (" + codes + "); run `otquad check` for details");
  }
  return soup;
}

}  // namespace otquad::cli
