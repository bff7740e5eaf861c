// Semi-discrete OT on a convex-polygon source domain (the N-gon disk of the O-grid layout):
// the domain type, power cells against a brute-force reference, the Jacobian, Newton
// convergence, input checks and the problem file's polygon form.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <numeric>
#include <random>
#include <string>

#include "core/common/convex_domain.h"
#include "core/common/errors.h"
#include "core/ot/ot_problem_io.h"
#include "core/ot/power_diagram.h"
#include "core/ot/semi_discrete_ot.h"
#include "tests/ot/ot_checks.h"

namespace otquad {
namespace {

double sum(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Uniform random points inside `domain`, by rejection from its bounding box.
std::vector<Eigen::Vector2d> random_points(int n, const ConvexDomain& domain, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Box2& b = domain.bounds();
  std::vector<Eigen::Vector2d> points;
  while (static_cast<int>(points.size()) < n) {
    const Eigen::Vector2d p(b.lo.x() + u(rng) * b.width(), b.lo.y() + u(rng) * b.height());
    if (domain.contains(p)) points.push_back(p);
  }
  return points;
}

std::vector<double> random_weights(std::size_t n, double scale, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-scale, scale);
  std::vector<double> w(n);
  for (double& x : w) x = u(rng);
  return w;
}

// Sutherland-Hodgman against {x : a.x <= b}, for the reference cells.
std::vector<Eigen::Vector2d> clip(const std::vector<Eigen::Vector2d>& in, const Eigen::Vector2d& a, double b) {
  std::vector<Eigen::Vector2d> out;
  for (std::size_t k = 0; k < in.size(); ++k) {
    const Eigen::Vector2d& p = in[(k + in.size() - 1) % in.size()];
    const Eigen::Vector2d& q = in[k];
    const double sp = a.dot(p) - b, sq = a.dot(q) - b;
    if (sp <= 0) out.push_back(p);
    if ((sp <= 0) != (sq <= 0)) out.push_back(p + sp / (sp - sq) * (q - p));
  }
  return out;
}

// Cell i by brute force, in coordinates relative to y_i (small cells far from the origin keep
// their digits): the whole domain polygon clipped by every other point's bisector.
std::vector<Eigen::Vector2d> reference_cell(const std::vector<Eigen::Vector2d>& domain, int i,
                                            const std::vector<Eigen::Vector2d>& y, const std::vector<double>& w) {
  std::vector<Eigen::Vector2d> cell;
  for (const auto& v : domain) cell.push_back(v - y[i]);
  for (std::size_t j = 0; j < y.size() && !cell.empty(); ++j) {
    if (static_cast<int>(j) == i) continue;
    const Eigen::Vector2d d = y[j] - y[i];
    // |z|^2 - wi <= |z - d|^2 - wj  <=>  2 z.d <= |d|^2 - (wj - wi)
    cell = clip(cell, 2 * d, d.squaredNorm() - (w[j] - w[i]));
  }
  return cell;
}

double polygon_area(const std::vector<Eigen::Vector2d>& p, Eigen::Vector2d* centroid = nullptr) {
  double twice = 0;
  Eigen::Vector2d moment = Eigen::Vector2d::Zero();
  for (std::size_t k = 0; k < p.size(); ++k) {
    const double c = cross(p[k], p[(k + 1) % p.size()]);
    twice += c;
    moment += c * (p[k] + p[(k + 1) % p.size()]);
  }
  if (centroid && twice > 0) *centroid = moment / (3 * twice);
  return 0.5 * twice;
}

// Areas tile the polygon to 1e-12, and every cell's area and centroid match the brute-force cell.
void check_against_reference(const ConvexDomain& domain, const std::vector<Eigen::Vector2d>& points,
                             const std::vector<double>& weights) {
  const PowerCells cells = compute_power_cells(points, weights, domain, true);
  REQUIRE(cells.areas.size() == points.size());
  CHECK(std::abs(sum(cells.areas) - domain.area()) <= 1e-12 * domain.area());
  std::vector<Eigen::Vector2d> outline = domain.polygon_vertices();
  if (domain.is_box())
    for (int c = 0; c < 4; ++c) outline.push_back(domain.bounds().corner(c));
  const double scale = domain.area();
  double worst_area = 0, worst_centroid = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    const double area = polygon_area(reference_cell(outline, static_cast<int>(i), points, weights), &c);
    c += points[i];
    worst_area = std::max(worst_area, std::abs(cells.areas[i] - area) / scale);
    if (area > 1e-9 * scale) {
      worst_centroid = std::max(worst_centroid, (cells.centroids[i] - c).norm());
      CHECK(domain.contains(cells.centroids[i]));
    }
  }
  CHECK(worst_area <= 1e-11);
  CHECK(worst_centroid <= 1e-9 * std::sqrt(scale));
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(points.size()));
  CHECK((cells.area_jacobian * ones).cwiseAbs().maxCoeff() <= 1e-9 * cells.area_jacobian.diagonal().maxCoeff());
}

// A long thin convex polygon (a 40-gon on an ellipse with axes 3 and 0.3), rotated: the inner
// disk is small, so most cells take the angular edge search.
ConvexDomain thin_polygon() {
  std::vector<Eigen::Vector2d> v;
  const double tilt = 0.4;
  for (int k = 0; k < 40; ++k) {
    const double a = 2 * std::numbers::pi * k / 40;
    const Eigen::Vector2d e(3 * std::cos(a), 0.3 * std::sin(a));
    v.emplace_back(1 + std::cos(tilt) * e.x() - std::sin(tilt) * e.y(), -2 + std::sin(tilt) * e.x() + std::cos(tilt) * e.y());
  }
  return ConvexDomain::polygon(v);
}

std::string code_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.code() + ": " + e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("ConvexDomain: the disk N-gon") {
  const Eigen::Vector2d center(0.3, -0.2);
  const ConvexDomain disk = make_disk_domain(center, 2.0, 1024);
  CHECK_FALSE(disk.is_box());
  CHECK_FALSE(convex_polygon_defect(disk.polygon_vertices()).has_value());
  const double exact = 1024 * 4.0 * std::tan(std::numbers::pi / 1024);
  CHECK(disk.area() == doctest::Approx(exact).epsilon(1e-13));
  CHECK((disk.area() - 4 * std::numbers::pi) / (4 * std::numbers::pi) == doctest::Approx(3.14e-6).epsilon(0.01));
  CHECK((disk.interior_point() - center).norm() <= 1e-12);
  CHECK(disk.inner_radius() == doctest::Approx(2.0).epsilon(1e-8));
  CHECK(disk.inner_radius() <= 2.0);
  // The whole circle is inside (edges touch it at their midpoints), a bit beyond is not.
  for (int k = 0; k < 5000; ++k) {
    const double a = 2 * std::numbers::pi * k / 5000;
    const Eigen::Vector2d u(std::cos(a), std::sin(a));
    CHECK(disk.contains(center + 2.0 * u));
    CHECK_FALSE(disk.contains(center + 2.0001 / std::cos(std::numbers::pi / 1024) * u));
  }
  CHECK(disk.contains(disk.polygon_vertices()[17]));
  CHECK_FALSE(disk.contains(disk.bounds().lo));
}

TEST_CASE("ConvexDomain: a box stays a box") {
  const Box2 box{{-1, 2}, {3, 2.5}};
  const ConvexDomain d = box;
  CHECK(d.is_box());
  CHECK(d.area() == box.area());
  CHECK(d.contains(box.corner(2)));
  CHECK_FALSE(d.contains({3.0000001, 2.2}));
}

TEST_CASE("convex_polygon_defect: names what is wrong") {
  const std::vector<Eigen::Vector2d> square = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  CHECK_FALSE(convex_polygon_defect(square).has_value());
  CHECK(convex_polygon_defect({{0, 0}, {1, 0}})->vertex == -1);
  const std::vector<Eigen::Vector2d> clockwise(square.rbegin(), square.rend());
  CHECK(convex_polygon_defect(clockwise).has_value());
  CHECK(convex_polygon_defect({{0, 0}, {1, 0}, {2, 0}, {1, 1}})->vertex == 1);           // collinear
  CHECK(convex_polygon_defect({{0, 0}, {1, 0}, {1, 0}, {1, 1}, {0, 1}}).has_value());   // repeated
  CHECK(convex_polygon_defect({{0, 0}, {1, 0}, {0.5, 0.2}, {1, 1}, {0, 1}})->vertex == 2);  // reflex
  CHECK(convex_polygon_defect({{0, 0}, {NAN, 0}, {1, 1}})->vertex == 1);
  std::vector<Eigen::Vector2d> star;  // pentagram: every turn left, winds twice
  for (int k = 0; k < 5; ++k) star.emplace_back(std::cos(4 * std::numbers::pi * k / 5), std::sin(4 * std::numbers::pi * k / 5));
  const auto defect = convex_polygon_defect(star);
  REQUIRE(defect.has_value());
  CHECK(defect->message.find("winds") != std::string::npos);
}

TEST_CASE("power cells on a polygon: match brute-force cells, tile the polygon") {
  SUBCASE("disk 1024-gon, Voronoi") {
    const ConvexDomain disk = make_disk_domain({0, 0}, 1.0, 1024);
    const auto points = random_points(300, disk, 1);
    check_against_reference(disk, points, std::vector<double>(points.size(), 0.0));
    const PowerCells cells = compute_power_cells(points, std::vector<double>(points.size(), 0.0), disk, false);
    CHECK(cells.empty_cells == 0);
  }
  SUBCASE("disk 64-gon off the origin, random weights") {
    const ConvexDomain disk = make_disk_domain({5, -3}, 0.5, 64);
    const auto points = random_points(200, disk, 2);
    check_against_reference(disk, points, random_weights(points.size(), 2e-3, 3));
  }
  SUBCASE("few points: cells hold the polygon's centre and span many edges") {
    const ConvexDomain disk = make_disk_domain({0, 0}, 1.0, 1024);
    const std::vector<Eigen::Vector2d> points = {{0.01, 0.02}, {0.5, 0.1}, {-0.3, -0.6}, {0.999, 0.0}};
    check_against_reference(disk, points, {0.0, 0.1, -0.05, 0.0});
  }
  SUBCASE("thin tilted polygon") {
    const ConvexDomain thin = thin_polygon();
    const auto points = random_points(150, thin, 4);
    check_against_reference(thin, points, random_weights(points.size(), 1e-2, 5));
  }
  SUBCASE("points on the polygon's vertices and edges") {
    const ConvexDomain hexagon = make_disk_domain({0, 0}, 1.0, 6);
    std::vector<Eigen::Vector2d> points = hexagon.polygon_vertices();
    for (int k = 0; k < 6; ++k) points.push_back(0.5 * (hexagon.polygon_vertices()[k] + hexagon.polygon_vertices()[(k + 1) % 6]));
    for (const auto& p : random_points(20, hexagon, 6)) points.push_back(p);
    for (const auto& p : points) REQUIRE(hexagon.contains(p));
    check_against_reference(hexagon, points, std::vector<double>(points.size(), 0.0));
  }
  SUBCASE("a box: interior cells built from their neighbours, some across the box's sides, hidden points") {
    const Box2 box{{-1.0, 0.0}, {2.0, 1.0}};
    const auto points = random_points(250, box, 9);
    std::vector<double> w = random_weights(points.size(), 4e-3, 10);
    w[0] += 0.05;  // a heavy cell that hides its neighbours
    check_against_reference(box, points, w);
    CHECK(compute_power_cells(points, w, box, false).empty_cells > 0);
  }
  SUBCASE("the unit square as a polygon gives the box's cells") {
    const Box2 box{{0, 0}, {1, 1}};
    const ConvexDomain square = ConvexDomain::polygon({{0, 0}, {1, 0}, {1, 1}, {0, 1}});
    const auto points = random_points(200, box, 7);
    const auto w = random_weights(points.size(), 1e-3, 8);
    const PowerCells a = compute_power_cells(points, w, box, false), b = compute_power_cells(points, w, square, false);
    for (std::size_t i = 0; i < points.size(); ++i) {
      CHECK(a.areas[i] == doctest::Approx(b.areas[i]).epsilon(1e-12));
      CHECK((a.centroids[i] - b.centroids[i]).norm() <= 1e-12);
    }
  }
}

TEST_CASE("power cells on a polygon: the Jacobian matches finite differences of the areas") {
  // A pentagon with points near its sides, so many facets are cut short by the boundary.
  const ConvexDomain pentagon = ConvexDomain::polygon({{0, 0}, {1, -0.1}, {1.4, 0.6}, {0.6, 1.2}, {-0.2, 0.7}});
  auto points = random_points(30, pentagon, 9);
  const auto& v = pentagon.polygon_vertices();
  for (int k = 0; k < 5; ++k) points.push_back(0.98 * (0.5 * (v[k] + v[(k + 1) % 5])) + 0.02 * pentagon.interior_point());
  const auto w = random_weights(points.size(), 2e-3, 10);
  const testing::JacobianCheck check = testing::check_area_jacobian(points, w, pentagon);
  CHECK(check.worst_error <= 1e-5 * check.max_diagonal);
  CHECK(check.min_diagonal > 0);
}

namespace {

void check_solution(const OtProblem& problem, const OtResult& result, double tolerance) {
  testing::check_ot_solution(problem, result, tolerance);
}

}  // namespace

TEST_CASE("solve_semi_discrete_ot on the disk: uniform masses") {
  OtProblem problem{make_disk_domain({0, 0}, 1.0, 1024), {}, {}};
  problem.points = random_points(2000, problem.domain, 11);
  problem.masses.assign(problem.points.size(), 1.0);
  OtOptions options;
  options.tolerance = 1e-6;
  const OtResult result = solve_semi_discrete_ot(problem, options);
  check_solution(problem, result, options.tolerance);
  CHECK(sum(result.areas) == doctest::Approx(problem.domain.area()).epsilon(1e-12));
}

TEST_CASE("solve_semi_discrete_ot on the disk: a strong bump") {
  OtProblem problem{make_disk_domain({0.5, 0.5}, 0.5, 1024), {}, {}};
  problem.points = random_points(3000, problem.domain, 12);
  // Mass ratio 1e4, the bump centred off the middle so that it reaches the boundary cells.
  const Eigen::Vector2d bump(0.75, 0.6);
  for (const auto& p : problem.points) problem.masses.push_back(1.0 + 1e4 * std::exp(-(p - bump).squaredNorm() / 0.01));
  OtOptions options;
  options.tolerance = 1e-5;
  const OtResult result = solve_semi_discrete_ot(problem, options);
  check_solution(problem, result, options.tolerance);
}

TEST_CASE("solve_semi_discrete_ot on a polygon: bad input") {
  const ConvexDomain disk = make_disk_domain({0, 0}, 1.0, 256);
  OtProblem problem{disk, random_points(20, disk, 13), std::vector<double>(20, 1.0)};
  SUBCASE("a point inside the bounding box but outside the disk") {
    problem.points[7] = {0.8, 0.8};
    const std::string error = code_of([&] { solve_semi_discrete_ot(problem); });
    CHECK(error.find("ot-point-outside") == 0);
    CHECK(error.find("point 7 (0.800000, 0.800000)") != std::string::npos);
  }
  SUBCASE("a point just outside an edge") {
    problem.points[3] = {1.0 + 1e-9, 0.0};  // the edge at angle 0 touches the unit circle there
    CHECK(code_of([&] { solve_semi_discrete_ot(problem); }).find("ot-point-outside: point 3 ") == 0);
  }
  SUBCASE("a clockwise polygon") {
    auto v = disk.polygon_vertices();
    std::reverse(v.begin(), v.end());
    problem.domain = ConvexDomain::polygon(v);
    CHECK(code_of([&] { solve_semi_discrete_ot(problem); }).find("ot-bad-domain") == 0);
  }
  SUBCASE("too few vertices") {
    problem.domain = ConvexDomain::polygon({{0, 0}, {1, 0}});
    CHECK(code_of([&] { solve_semi_discrete_ot(problem); }).find("ot-bad-domain") == 0);
  }
  SUBCASE("points on the boundary are accepted") {
    problem.points[0] = disk.polygon_vertices()[5];
    problem.points[1] = {1.0, 0.0};
    CHECK(solve_semi_discrete_ot(problem).converged);
  }
}

TEST_CASE("ot problem file: polygon domain round trip and errors") {
  OtProblem problem{make_disk_domain({0.1, 0.2}, 0.7, 33), {}, {}};
  problem.points = random_points(40, problem.domain, 14);
  problem.masses = random_weights(40, 1.0, 15);
  for (double& m : problem.masses) m = 2 + m;
  const std::string text = format_ot_problem(problem);
  CHECK(text.rfind("polygon 33\n", 0) == 0);
  const OtProblem back = parse_ot_problem(text, "memory");
  REQUIRE_FALSE(back.domain.is_box());
  CHECK(back.domain.polygon_vertices() == problem.domain.polygon_vertices());
  CHECK(back.domain.area() == problem.domain.area());
  CHECK(back.points == problem.points);
  CHECK(back.masses == problem.masses);

  const auto error = [](const std::string& t) { return code_of([&] { parse_ot_problem(t, "p.txt"); }); };
  CHECK(error("polygon 2\n0 0\n1 0\n").find("parse-error: p.txt:1: expected 'polygon N'") == 0);
  CHECK(error("polygon three\n").find("parse-error: p.txt:1:") == 0);
  CHECK(error("polygon 3 4\n").find("parse-error: p.txt:1:") == 0);
  // The third vertex line is a point line: the vertex count is wrong.
  CHECK(error("polygon 3\n0 0\n1 0\n0.5 0.5 1\n").find("parse-error: p.txt:4: expected a polygon vertex") == 0);
  CHECK(error("polygon 4\n0 0\n\n1 0\n1 1\n").find("parse-error: p.txt:5: the polygon has 3 of its 4 vertices") == 0);
  // Clockwise: the first vertex already turns right; it is on line 3.
  CHECK(error("\npolygon 3\n0 0\n0 1\n1 0\n0.2 0.2 1\n").find("ot-bad-domain: p.txt:3: vertex 0") == 0);
  CHECK(error("polygon 4\n0 0\n1 0\n0.5 0.2\n0 1\n").find("ot-bad-domain: p.txt:4: vertex 2") == 0);
  CHECK(error("polygonal 3\n").find("parse-error: p.txt:1: expected the domain 'x0 y0 x1 y1' or 'polygon N'") == 0);
  // The box form is unchanged.
  const OtProblem box = parse_ot_problem("0 0 2 1\n0.5 0.5 1\n", "memory");
  CHECK(box.domain.is_box());
  CHECK(box.domain.area() == 2.0);
}

}  // namespace otquad
