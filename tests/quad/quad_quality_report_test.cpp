#include <cmath>

#include <doctest/doctest.h>

#include "core/common/errors.h"
#include "core/quad/quad_mesh.h"

using namespace otquad;

namespace {

// Quads side by side along x: a unit square, a 20-degree rhombus, an arrow head (reflex corner)
// and a 2:1 rectangle, each with its own nodes and parameters.
QuadMesh strip() {
  QuadMesh q;
  const double s = std::sin(20 * M_PI / 180), c = std::cos(20 * M_PI / 180);
  const std::vector<std::array<Eigen::Vector3d, 4>> shapes = {
      {{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}},
      {{{0, 0, 0}, {1, 0, 0}, {1 + c, s, 0}, {c, s, 0}}},
      {{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0.5, 0.3, 0}}},
      {{{0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {0, 1, 0}}}};
  for (size_t k = 0; k < shapes.size(); ++k) {
    std::array<int, 4> ids;
    for (int m = 0; m < 4; ++m) {
      ids[m] = static_cast<int>(q.nodes.size());
      q.nodes.push_back(shapes[k][m] + Eigen::Vector3d(3.0 * k, 0, 0));
      q.params.emplace_back(double(k), double(m));
    }
    q.quads.push_back(ids);
  }
  return q;
}

}  // namespace

TEST_CASE("measure_quad_quality: gate counts and the worst quads, located") {
  const QuadMesh q = strip();
  const QuadQuality quality = measure_quad_quality(q);
  CHECK(quality.non_positive_jacobian == 1);
  CHECK(quality.below_sj_0_3 == 1);  // the rhombus has SJ sin 20 = 0.34
  CHECK(quality.angle_below_30 == 1);  // the arrow's sharpest corner is 31 degrees
  CHECK(quality.angle_above_150 == 2);
  CHECK(quality.angle_outside_30_150 == 2);
  CHECK(quality.failing_any_gate == 2);
  REQUIRE(quality.worst.size() == 4);  // fewer quads than the default 20
  CHECK(quality.worst[0].quad == 2);
  CHECK(quality.worst[0].quad == quality.worst_quad);
  CHECK(quality.worst[1].quad == 1);
  for (size_t k = 1; k < quality.worst.size(); ++k)
    CHECK(quality.worst[k - 1].shape.scaled_jacobian <= quality.worst[k].shape.scaled_jacobian);
  const QuadDefect& arrow = quality.worst[0];
  CHECK(arrow.fails == std::vector<std::string>{"scaled-jacobian<=0", "scaled-jacobian<0.3", "angle>150"});
  CHECK(arrow.centre.x() == doctest::Approx(6 + 2.5 / 4));
  CHECK(arrow.has_param);
  CHECK(arrow.param_centre.x() == doctest::Approx(2.0));
  CHECK(arrow.param_centre.y() == doctest::Approx(1.5));
  const QuadDefect& rhombus = quality.worst[1];
  CHECK(rhombus.shape.min_angle_deg == doctest::Approx(20.0));
  CHECK(rhombus.fails == std::vector<std::string>{"angle<30", "angle>150"});
  CHECK(quality.worst[3].fails.empty());
}

TEST_CASE("measure_quad_quality: worst_count bounds the list, without parameters none are located") {
  QuadMesh q = strip();
  q.params.clear();
  const QuadQuality two = measure_quad_quality(q, 2);
  REQUIRE(two.worst.size() == 2);
  CHECK(!two.worst[0].has_param);
  CHECK(two.worst_quad == 2);
  const QuadQuality none = measure_quad_quality(q, 0);
  CHECK(none.worst.empty());
  CHECK(none.worst_quad == 2);
  CHECK_THROWS_AS(measure_quad_quality(q, -1), InputError);
}
