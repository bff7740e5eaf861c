#include <cmath>

#include <doctest/doctest.h>

#include "core/quad/quad_mesh.h"

using namespace otquad;

namespace {

QuadMesh single_quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                     const Eigen::Vector3d& d) {
  QuadMesh q;
  q.nodes = {a, b, c, d};
  q.quads = {{0, 1, 2, 3}};
  return q;
}

}  // namespace

TEST_CASE("measure_quad_quality: a rectangle is perfect but for its edge ratio") {
  const QuadQuality q = measure_quad_quality(single_quad({0, 0, 5}, {3, 0, 5}, {3, 1, 5}, {0, 1, 5}));
  CHECK(q.scaled_jacobian.min == doctest::Approx(1.0));
  CHECK(q.min_angle_deg.min == doctest::Approx(90.0));
  CHECK(q.max_angle_deg.max == doctest::Approx(90.0));
  CHECK(q.edge_ratio.max == doctest::Approx(3.0));
  CHECK(q.warp_deg.max == doctest::Approx(0.0));
  CHECK(q.non_positive_jacobian == 0);
  CHECK(q.worst_quad == 0);
}

TEST_CASE("measure_quad_quality: a rhombus of 60 degrees") {
  const double s = std::sqrt(3.0) / 2;
  const QuadQuality q = measure_quad_quality(single_quad({0, 0, 0}, {1, 0, 0}, {1.5, s, 0}, {0.5, s, 0}));
  CHECK(q.scaled_jacobian.min == doctest::Approx(s));
  CHECK(q.min_angle_deg.min == doctest::Approx(60.0));
  CHECK(q.max_angle_deg.max == doctest::Approx(120.0));
  CHECK(q.edge_ratio.max == doctest::Approx(1.0));
}

TEST_CASE("measure_quad_quality: a non-convex quad has a non-positive Jacobian and a reflex angle") {
  // Arrow head: the corner (0.5, 0.3) points inwards.
  QuadMesh m = single_quad({0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0.5, 0.3, 0});
  // A second, good quad so the worst one has to be found.
  m.nodes.insert(m.nodes.end(), {{2, 0, 0}, {3, 0, 0}, {3, 1, 0}, {2, 1, 0}});
  m.quads.insert(m.quads.begin(), {4, 5, 6, 7});
  const QuadQuality q = measure_quad_quality(m);
  CHECK(q.non_positive_jacobian == 1);
  CHECK(q.worst_quad == 1);
  CHECK(q.scaled_jacobian.min < 0);
  CHECK(q.max_angle_deg.max > 180.0);
  CHECK(q.scaled_jacobian.count == 2);
}

TEST_CASE("measure_quad_quality: warp of a folded quad is its dihedral angle") {
  // Square folded by 90 degrees along the diagonal 0-2.
  const QuadQuality q = measure_quad_quality(single_quad({0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}));
  CHECK(q.warp_deg.max == doctest::Approx(0.0));
  const QuadQuality folded =
      measure_quad_quality(single_quad({0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0.5, 0.5, std::sqrt(0.5)}));
  CHECK(folded.warp_deg.max == doctest::Approx(90.0));
}

TEST_CASE("measure_quad_quality: collapsed edges and empty meshes stay finite") {
  const QuadQuality q = measure_quad_quality(single_quad({0, 0, 0}, {1, 0, 0}, {1, 0, 0}, {0, 1, 0}));
  CHECK(std::isfinite(q.edge_ratio.max));
  CHECK(q.non_positive_jacobian == 1);
  const QuadQuality empty = measure_quad_quality(QuadMesh{});
  CHECK(empty.scaled_jacobian.count == 0);
  CHECK(empty.worst_quad == -1);
}
