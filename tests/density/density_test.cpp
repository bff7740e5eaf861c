#include <doctest/doctest.h>

#include <cmath>
#include <numeric>

#include "core/density/density.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;

TEST_CASE("evaluate_density: base, a bump at its centre and far away, vertex_scale") {
  const TriMesh mesh = testing::grid_mesh(10, 10, 10.0, 10.0);
  DensityField field;
  field.base = 2.0;
  field.bumps.push_back({Eigen::Vector3d(0, 0, 0), std::nullopt, 1.0, 3.0});
  field.vertex_scale.assign(mesh.num_vertices(), 1.0);
  field.vertex_scale[5] = 0.5;
  const auto rho = evaluate_density(field, mesh.positions);
  CHECK(rho[0] == doctest::Approx(5.0));                               // centre: base + amplitude
  CHECK(rho[mesh.num_vertices() - 1] == doctest::Approx(2.0).epsilon(1e-9));  // far corner
  const double d2 = mesh.positions[5].squaredNorm();
  CHECK(rho[5] == doctest::Approx(0.5 * (2.0 + 3.0 * std::exp(-d2 / 2.0))));
}

TEST_CASE("check_density_field: every rule names its pointer") {
  const TriMesh mesh = testing::grid_mesh(4, 4, 1.0, 1.0);
  auto first_pointer = [&](const DensityField& f) {
    const auto errors = check_density_field(f, mesh.positions);
    return errors.empty() ? std::string("none") : errors.front().pointer;
  };
  DensityField ok;
  ok.bumps.push_back({std::nullopt, 3, 0.5, 1.0});
  CHECK(first_pointer(ok) == "none");

  DensityField bad_vertex = ok;
  bad_vertex.bumps[0].vertex = 25;  // the grid has 25 vertices: ids 0..24
  CHECK(first_pointer(bad_vertex) == "/density/bumps/0/vertex");

  DensityField bad_sigma = ok;
  bad_sigma.bumps[0].sigma = 0;
  CHECK(first_pointer(bad_sigma) == "/density/bumps/0/sigma");

  DensityField nan_amp = ok;
  nan_amp.bumps[0].amplitude = std::nan("");
  CHECK(first_pointer(nan_amp) == "/density/bumps/0/amplitude");

  DensityField wrong_length;
  wrong_length.vertex_scale.assign(3, 1.0);
  CHECK(first_pointer(wrong_length) == "/density/vertex_scale");

  DensityField non_positive_scale;
  non_positive_scale.vertex_scale.assign(mesh.num_vertices(), 1.0);
  non_positive_scale.vertex_scale[7] = 0.0;
  CHECK(first_pointer(non_positive_scale) == "/density/vertex_scale/7");

  DensityField negative_rho;
  negative_rho.bumps.push_back({Eigen::Vector3d(0.5, 0.5, 0), std::nullopt, 0.2, -1.5});
  const auto errors = check_density_field(negative_rho, mesh.positions);
  REQUIRE(errors.size() == 1);
  CHECK(errors[0].pointer == "/density");
  CHECK(errors[0].message.find("vertex 12") != std::string::npos);  // (0.5, 0.5) is vertex 12

  DensityField negative_but_positive;  // a dip that keeps rho > 0 is allowed
  negative_but_positive.bumps.push_back({Eigen::Vector3d(0.5, 0.5, 0), std::nullopt, 0.2, -0.9});
  CHECK(check_density_field(negative_but_positive, mesh.positions).empty());
}

TEST_CASE("target_masses: proportional to rho times area and summing to the total") {
  const std::vector<double> rho{1, 2, 4}, area{1, 1, 0.5};
  const auto nu = target_masses(rho, area, 10.0);
  CHECK(std::accumulate(nu.begin(), nu.end(), 0.0) == doctest::Approx(10.0).epsilon(1e-15));
  CHECK(nu[1] == doctest::Approx(2 * nu[0]));
  CHECK(nu[2] == doctest::Approx(2 * nu[0]));
}
