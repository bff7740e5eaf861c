#include "core/ot/coincident_points.h"

#include <random>

#include <doctest/doctest.h>

#include "core/common/errors.h"
#include "core/ot/semi_discrete_ot.h"

using namespace otquad;

namespace {

std::vector<Eigen::Vector2d> random_points(int n, Eigen::Vector2d offset, double size, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, size);
  std::vector<Eigen::Vector2d> points(n);
  for (auto& p : points) p = offset + Eigen::Vector2d(u(rng), u(rng));
  return points;
}

// The brute-force answer: the pair with the smallest first index, then second, closer than d.
std::optional<CoincidentPair> brute_force(const std::vector<Eigen::Vector2d>& points, double d) {
  for (int a = 0; a < static_cast<int>(points.size()); ++a)
    for (int b = a + 1; b < static_cast<int>(points.size()); ++b)
      if ((points[a] - points[b]).norm() < d) return CoincidentPair{a, b, (points[a] - points[b]).norm()};
  return std::nullopt;
}

}  // namespace

TEST_CASE("find_coincident_points: agrees with brute force, at any offset") {
  for (const Eigen::Vector2d& offset : {Eigen::Vector2d(0, 0), Eigen::Vector2d(-3.5e4, 1.2e4)}) {
    std::vector<Eigen::Vector2d> points = random_points(2000, offset, 1.0, 3);
    CHECK_FALSE(find_coincident_points(points, 1e-9).has_value());
    CHECK_FALSE(brute_force(points, 1e-9).has_value());
    // Pairs closer than the threshold, in cells on both sides of a cell boundary.
    points[1500] = points[700] + Eigen::Vector2d(3e-10, -2e-10);
    points[1200] = points[900] + Eigen::Vector2d(0, 5e-10);
    const auto found = find_coincident_points(points, 1e-9);
    const auto expected = brute_force(points, 1e-9);
    REQUIRE(found.has_value());
    REQUIRE(expected.has_value());
    CHECK(found->a == expected->a);
    CHECK(found->b == expected->b);
    CHECK(found->a == 700);
    CHECK(found->distance == doctest::Approx(expected->distance));
    // A pair just beyond the threshold is not one.
    points[1500] = points[700] + Eigen::Vector2d(1.01e-9, 0);
    points[1200] = points[900] + Eigen::Vector2d(0, -1.5e-9);
    CHECK_FALSE(find_coincident_points(points, 1e-9).has_value());
  }
}

TEST_CASE("find_coincident_points: crowded points, pairs across every neighbouring cell") {
  // 400 points in a 20 x 20 block of threshold-sized cells: close pairs in all eight directions;
  // each cut of the list must give brute force's pair.
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const std::vector<Eigen::Vector2d> points = random_points(400, Eigen::Vector2d(-7.25, 3.5), 20.0, seed);
    for (const int n : {2, 10, 40, 400}) {
      const std::vector<Eigen::Vector2d> head(points.begin(), points.begin() + n);
      const auto found = find_coincident_points(head, 1.0);
      const auto expected = brute_force(head, 1.0);
      REQUIRE(found.has_value() == expected.has_value());
      if (!found) continue;
      CHECK(found->a == expected->a);
      CHECK(found->b == expected->b);
    }
  }
}

TEST_CASE("solve_semi_discrete_ot: refuses sites closer than the power diagram separates") {
  const ConvexDomain domain = Box2{{0, 0}, {1, 1}};
  OtProblem problem{domain, random_points(200, {0.05, 0.05}, 0.9, 11), std::vector<double>(200, 1.0)};
  problem.points[150] = problem.points[40] + Eigen::Vector2d(1e-14, 0);
  try {
    solve_semi_discrete_ot(problem);
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK(e.code() == "ot-duplicate-point");
    CHECK(std::string(e.what()).find("points 40 and 150") != std::string::npos);
  }
  // 1e-8 apart (relative) is still solvable, and solved.
  problem.points[150] = problem.points[40] + Eigen::Vector2d(1e-8, 0);
  const OtResult result = solve_semi_discrete_ot(problem);
  CHECK(result.converged);
}
