#include "core/pipeline/report_warnings.h"

#include <cmath>
#include <cstdio>

namespace otquad {

namespace {

std::string format(const char* fmt, auto... args) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, fmt, args...);
  return buffer;
}

// "quad 89 at (0.104, -44.6, 6.30), scaled Jacobian -0.221": where a user looks first.
std::string describe_worst(const QuadQuality& quality) {
  if (quality.worst.empty()) return {};
  const QuadDefect& d = quality.worst.front();
  return format("quad %d at (%.6g, %.6g, %.6g), scaled Jacobian %.3f, corner angles %.0f-%.0f deg", d.quad,
                d.centre.x(), d.centre.y(), d.centre.z(), d.shape.scaled_jacobian, d.shape.min_angle_deg,
                d.shape.max_angle_deg);
}

void add_quad_warnings(const PipelineReport& report, std::vector<std::string>& out) {
  const QuadQuality& q = report.quality;
  if (q.non_positive_jacobian > 0) {
    out.push_back(format("%ld of %d quads are folded or inverted (scaled Jacobian <= 0); the worst: ",
                         q.non_positive_jacobian, report.num_quads) +
                  describe_worst(q));
  } else if (q.failing_any_gate > 0) {
    out.push_back(format("%ld of %d quads miss the element-quality gates (scaled Jacobian >= %.1f, corner "
                         "angles %.0f-%.0f deg); the worst: ",
                         q.failing_any_gate, report.num_quads, kGateScaledJacobian, kGateMinAngleDeg,
                         kGateMaxAngleDeg) +
                  describe_worst(q));
  }
}

void add_density_warning(const PipelineReport& report, std::vector<std::string>& out) {
  // A constant rho gives no spread to regress on; the slope then says nothing.
  if (!(report.rho_max > report.rho_min * (1 + 1e-9))) return;
  const DensityFidelity& f = report.density_fidelity;
  if (std::abs(f.slope + 1) <= kDensitySlopeTolerance && f.r_squared >= kDensityMinRSquared) return;
  out.push_back(format("the quads follow rho only loosely: log quad area against log rho has slope %.3f (promise "
                       "-1 +/- %.1f) and R^2 %.3f (promise >= %.1f)",
                       f.slope, kDensitySlopeTolerance, f.r_squared, kDensityMinRSquared));
}

void add_map_warnings(const PipelineReport& report, std::vector<std::string>& out) {
  const auto& [path, reason] = report.disk_conformal
                                   ? std::pair{report.disk_conformal->path, report.disk_conformal->fallback_reason}
                                   : std::pair{report.conformal.path, report.conformal.fallback_reason};
  if (!reason.empty()) out.push_back("the conformal map (path " + path + "): " + reason);
  if (report.narrow_trim)
    out.push_back(format("the whole mesh could not be meshed, so its parts narrower than %.3g (a quad's size) were "
                         "trimmed: %d triangles, %.1f %% of the surface area; the quads cover the rest only",
                         report.narrow_trim->width, report.narrow_trim->faces,
                         100 * report.narrow_trim->area_fraction));
  if (report.inverted_after_repair > 0)
    out.push_back(format("%d triangle(s) of the parameterisation are still inverted after the repair",
                         report.inverted_after_repair));
  if (report.reembedded_vertices > 0)
    out.push_back(format("untangling the moved vertices needed a re-embedding: %d vertices within %d rings of the "
                         "tangles were placed by Floater's weights instead of OT, so the quads there follow rho less "
                         "closely",
                         report.reembedded_vertices, report.reembed_rings));
}

}  // namespace

std::vector<std::string> report_warnings(const PipelineReport& report) {
  std::vector<std::string> out;
  add_quad_warnings(report, out);
  add_density_warning(report, out);
  add_map_warnings(report, out);
  return out;
}

}  // namespace otquad
