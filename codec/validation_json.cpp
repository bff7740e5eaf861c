#include "codec/validation_json.h"

namespace otquad::codec {

nlohmann::json to_json(const ValidationReport& report) {
  nlohmann::json issues = nlohmann::json::array();
  for (const ValidationIssue& issue : report.issues) {
    issues.push_back({
        {"code", issue.code},
        {"severity", issue.severity == Severity::error ? "error" : "warning"},
        {"message", issue.message},
        {"count", issue.count},
        {"vertices", issue.vertices},
        {"faces", issue.faces},
    });
  }
  return {
      {"valid", report.is_valid_disk()},
      {"vertices", report.num_vertices},
      {"faces", report.num_faces},
      {"referenced_vertices", report.referenced_vertices},
      {"components", report.components},
      {"boundary_loops", report.boundary_loops},
      {"euler_characteristic", report.euler_characteristic},
      {"genus", report.genus ? nlohmann::json(*report.genus) : nlohmann::json(nullptr)},
      {"issues", std::move(issues)},
  };
}

}  // namespace otquad::codec
