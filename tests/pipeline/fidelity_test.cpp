#include <doctest/doctest.h>

#include <cmath>

#include "core/pipeline/fidelity.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;

TEST_CASE("density_fidelity: quads whose area is exactly 1/rho give slope -1 and R^2 1") {
  QuadMesh quads;
  std::vector<double> node_rho;
  // Separate unit-aspect squares, side s, with rho = 1/s^2 at all four nodes.
  for (int k = 0; k < 20; ++k) {
    const double s = 0.5 + 0.1 * k, x0 = 10.0 * k;
    const int base = static_cast<int>(quads.nodes.size());
    for (auto [dx, dy] : {std::pair{0., 0.}, {s, 0.}, {s, s}, {0., s}}) {
      quads.nodes.emplace_back(x0 + dx, dy, 0.0);
      node_rho.push_back(1.0 / (s * s));
    }
    quads.quads.push_back({base, base + 1, base + 2, base + 3});
  }
  const DensityFidelity fit = density_fidelity(quads, node_rho);
  CHECK(fit.quads == 20);
  CHECK(fit.slope == doctest::Approx(-1.0));
  CHECK(fit.r_squared == doctest::Approx(1.0));
}

TEST_CASE("area_log_ratio: an area-proportional parameterisation gives all zeros") {
  const TriMesh mesh = testing::height_field_mesh(8, 8, 1.0, 1.0, [](double x, double y) { return 0.3 * x * y; });
  // Uniform rho and the parameterisation equal to the surface itself scaled: ratios are constant
  // only for flat meshes, so use the flat grid for exactness and the height field for sign.
  const TriMesh flat = testing::grid_mesh(8, 8, 1.0, 1.0);
  std::vector<Eigen::Vector2d> uv;
  for (const auto& p : flat.positions) uv.emplace_back(3 * p.x(), 3 * p.y());
  const std::vector<double> rho(flat.num_vertices(), 2.0);
  const Summary s = area_log_ratio(flat, uv, rho);
  CHECK(s.count == flat.num_faces());
  CHECK(std::abs(s.mean) < 1e-12);
  CHECK(s.std < 1e-12);
  // On the curved surface the flat parameterisation shrinks the steep triangles: spread > 0.
  CHECK(area_log_ratio(mesh, uv, rho).std > 1e-3);
}
