// Corner quads of the whole pipeline (uniform density, 4000 quads) for the automatic corners or
// given ones: per corner the boundary angle predicted by boundary_corner_angle_deg and the angle
// the corner quad actually has at the corner node, plus the quad mesh's worst scaled Jacobian and
// largest angle. Prints a markdown table.
// usage: bench_corners [--choose-only] MESH[:a,b,c,d] ...  (--choose-only: the automatic choice only)   (a..d: 0-based corner ids in boundary loop order)
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "core/conformal/rectangle_map.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"
#include "core/pipeline/pipeline.h"

using namespace otquad;
namespace fs = std::filesystem;

namespace {

// Angle of quad q at its node `at` (degrees, signed by the quad's Newell normal: > 180 reflex).
double quad_angle_at(const QuadMesh& quads, const std::array<int, 4>& q, int at) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (int k = 0; k < 4; ++k) n += quads.nodes[q[k]].cross(quads.nodes[q[(k + 1) % 4]]);
  n.normalize();
  const Eigen::Vector3d p = quads.nodes[q[at]];
  const Eigen::Vector3d a = quads.nodes[q[(at + 1) % 4]] - p, b = quads.nodes[q[(at + 3) % 4]] - p;
  double angle = std::atan2(n.dot(a.cross(b)), a.dot(b) - a.dot(n) * b.dot(n));
  if (angle < 0) angle += 2 * std::numbers::pi;
  return angle * 180 / std::numbers::pi;
}

}  // namespace

int main(int argc, char** argv) {
  std::printf("| mesh | corners | method | modulus | predicted h / 2h (deg) | corner quads (deg) | min SJ at quad (i, j) | max angle |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  bool choose_only = false;
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i], file = arg;
    if (arg == "--choose-only") {
      choose_only = true;
      continue;
    }
    PipelineSpec spec;
    if (const auto colon = arg.rfind(':'); colon != std::string::npos) {
      file = arg.substr(0, colon);
      std::stringstream list(arg.substr(colon + 1));
      std::array<int, 4> corners{};
      char comma;
      list >> corners[0] >> comma >> corners[1] >> comma >> corners[2] >> comma >> corners[3];
      spec.corners = corners;
    }
    try {
      const PolygonSoup soup = read_polygon_soup(file);
      const TriMesh mesh = to_tri_mesh(soup);
      if (choose_only) {
        std::string method;
        const auto corners = choose_rectangle_corners(mesh, &method);
        const double h = default_corner_scale(mesh);
        std::printf("| %s | %d,%d,%d,%d | %s |", fs::path(file).filename().c_str(), corners[0], corners[1],
                    corners[2], corners[3], method.c_str());
        for (int k = 0; k < 4; ++k)
          std::printf(" %.0f/%.0f", boundary_corner_angle_deg(mesh, corners[k], h),
                      boundary_corner_angle_deg(mesh, corners[k], 2 * h));
        std::printf(" |\n");
        continue;
      }
      const PipelineResult result = run_pipeline(soup, spec);
      const PipelineReport& r = result.report;
      const auto& c = r.conformal;
      std::string predicted, actual;
      char text[64];
      for (int k = 0; k < 4; ++k) {
        std::snprintf(text, sizeof text, "%s%.0f/%.0f", k ? ", " : "", c.corner_angles_deg[k],
                      boundary_corner_angle_deg(mesh, c.corners[k], 2 * c.corner_scale));
        predicted += text;
      }
      const QuadMesh& quads = result.quads;
      const std::array<int, 4> corner_nodes = {0, quads.nx, quads.ny * (quads.nx + 1) + quads.nx,
                                               quads.ny * (quads.nx + 1)};
      for (int k = 0; k < 4; ++k)
        for (const auto& q : quads.quads)
          for (int at = 0; at < 4; ++at)
            if (q[at] == corner_nodes[k]) {
              std::snprintf(text, sizeof text, "%s%.0f", actual.empty() ? "" : ", ", quad_angle_at(quads, q, at));
              actual += text;
            }
      const int worst = r.quality.worst_quad;
      std::printf("| %s | %d,%d,%d,%d | %s | %.3f | %s | %s | %.3f at (%d, %d) of %d x %d | %.1f |\n",
                  fs::path(file).filename().c_str(), c.corners[0], c.corners[1], c.corners[2], c.corners[3],
                  c.corner_method.c_str(), c.modulus, predicted.c_str(), actual.c_str(), r.quality.scaled_jacobian.min,
                  worst % quads.nx, worst / quads.nx, quads.nx, quads.ny, r.quality.max_angle_deg.max);
      std::fflush(stdout);
    } catch (const std::exception& e) {
      std::printf("| %s | error: %s |\n", fs::path(file).filename().c_str(), e.what());
    }
  }
  return 0;
}
