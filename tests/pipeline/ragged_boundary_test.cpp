// Scans with ragged boundaries: a narrow peninsula, which a conformal map squeezes exponentially
// in its length over its width, must still mesh.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "core/mesh/topology.h"
#include "core/mesh/validate.h"
#include "core/pipeline/pipeline.h"
#include "tests/pipeline/pipeline_checks.h"

using namespace otquad;

namespace {

// An n x n grid of squares on [0, 1]^2 with a strip one square wide and `length` squares long
// standing on its top edge (a peninsula of length / width = `length`), each square split into two
// counter-clockwise triangles; z is a gentle bump so the surface is not flat.
PolygonSoup grid_with_peninsula(int n, int length) {
  PolygonSoup soup;
  const double h = 1.0 / n;
  auto z = [](double x, double y) { return 0.1 * std::sin(2.0 * x) * std::cos(1.5 * y); };
  auto add = [&](double x, double y) {
    soup.positions.emplace_back(x, y, z(x, y));
    return soup.num_vertices() - 1;
  };
  auto triangle = [&](int a, int b, int c) {
    for (int v : {a, b, c}) soup.face_indices.push_back(v);
    soup.face_offsets.push_back(static_cast<int>(soup.face_indices.size()));
  };
  auto square = [&](int a, int b, int c, int d) { triangle(a, b, c), triangle(a, c, d); };  // a b c d ccw
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) add(i * h, j * h);
  auto id = [n](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) square(id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
  const int column = n / 2;
  int left = id(column, n), right = id(column + 1, n);
  for (int k = 1; k <= length; ++k) {
    const int next_left = add(column * h, 1 + k * h), next_right = add((column + 1) * h, 1 + k * h);
    square(left, right, next_right, next_left);
    left = next_left, right = next_right;
  }
  return soup;
}

}  // namespace

TEST_CASE("ragged boundary: the test mesh is a disk whose peninsula is long and narrow") {
  const PolygonSoup soup = grid_with_peninsula(12, 14);
  CHECK(soup.num_faces() == 2 * (12 * 12 + 14));
  CHECK(boundary_loop(to_tri_mesh(soup)).size() == 4 * 12 + 2 * 14);
}

TEST_CASE("ragged boundary: a peninsula the conformal map squeezes below precision still meshes") {
  const PolygonSoup soup = grid_with_peninsula(12, 14);
  for (const double amplitude : {0.0, 8.0}) {
    CAPTURE(amplitude);
    PipelineSpec spec;
    spec.layout = Layout::rectangle;
    spec.quads.target_count = 400;
    if (amplitude > 0) spec.density.bumps.push_back({Eigen::Vector3d(0.5, 0.5, 0), std::nullopt, 0.15, amplitude});
    const PipelineResult r = run_pipeline(soup, spec);
    // The conformal map put two peninsula vertices closer than double precision separates; the
    // report says the map was replaced and where.
    CHECK(r.report.conformal.path == "floater-arclength");
    CHECK(r.report.conformal.fallback_reason.find("squeezes the surface near") != std::string::npos);
    testing::check_result(r, spec, true);
    CHECK(r.report.quality.non_positive_jacobian == 0);
    if (amplitude > 0) {
      CHECK(r.report.density_fidelity.slope == doctest::Approx(-1.0).epsilon(0.1));
      CHECK(r.report.density_fidelity.r_squared >= 0.9);
    }
  }
}
