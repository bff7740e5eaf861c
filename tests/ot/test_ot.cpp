// Semi-discrete OT: power diagram invariants, Newton convergence, input checks, problem files.
#include <doctest/doctest.h>

#include <cmath>
#include <numeric>
#include <random>
#include <stop_token>
#include <string>

#include "core/common/errors.h"
#include "core/ot/newton_system.h"
#include "core/ot/ot_multilevel.h"
#include "core/ot/ot_problem_io.h"
#include "core/ot/power_diagram.h"
#include "core/ot/power_diagram_engine.h"
#include "core/ot/semi_discrete_ot.h"
#include "tests/ot/ot_checks.h"

namespace otquad {
namespace {

const Box2 kDomain{{-0.2, -0.1}, {1.3, 0.9}};

double sum(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

// Random points with a smooth (non-uniform) density inside `domain`, by rejection.
std::vector<Eigen::Vector2d> random_points(int n, const Box2& domain, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector2d> points;
  while (static_cast<int>(points.size()) < n) {
    const double s = u(rng), t = u(rng);
    const double density = 0.3 + 0.7 * std::pow(std::sin(3.0 * s) * std::cos(2.0 * t), 2);
    if (u(rng) > density) continue;
    points.emplace_back(domain.lo.x() + s * domain.width(), domain.lo.y() + t * domain.height());
  }
  return points;
}

// Masses with a Gaussian bump: max/min ratio about `ratio`.
std::vector<double> bump_masses(const std::vector<Eigen::Vector2d>& points, const Box2& domain, double ratio) {
  std::vector<double> masses;
  const Eigen::Vector2d c = domain.center();
  const double r = 0.15 * std::min(domain.width(), domain.height());
  for (const auto& p : points) masses.push_back(1.0 + (ratio - 1.0) * std::exp(-(p - c).squaredNorm() / (r * r)));
  return masses;
}

// x lies in the (closed) power cell of i, up to a small tolerance.
bool in_power_cell(const Eigen::Vector2d& x, int i, const std::vector<Eigen::Vector2d>& y,
                   const std::vector<double>& w) {
  const double own = (x - y[i]).squaredNorm() - w[i];
  for (std::size_t j = 0; j < y.size(); ++j)
    if ((x - y[j]).squaredNorm() - w[j] < own - 1e-9) return false;
  return true;
}

void check_tiling(const std::vector<Eigen::Vector2d>& points, const std::vector<double>& weights, const Box2& domain) {
  const PowerCells cells = compute_power_cells(points, weights, domain, true);
  REQUIRE(cells.areas.size() == points.size());
  CHECK(std::abs(sum(cells.areas) - domain.area()) <= 1e-12 * domain.area());
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(points.size()));
  CHECK((cells.area_jacobian * ones).cwiseAbs().maxCoeff() <= 1e-9 * cells.area_jacobian.diagonal().maxCoeff());
  const Eigen::SparseMatrix<double> transposed = cells.area_jacobian.transpose();
  CHECK((cells.area_jacobian - transposed).norm() == 0.0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (cells.areas[i] <= 0) continue;
    const Eigen::Vector2d& c = cells.centroids[i];
    CHECK(c.x() >= domain.lo.x() - 1e-12);
    CHECK(c.x() <= domain.hi.x() + 1e-12);
    CHECK(c.y() >= domain.lo.y() - 1e-12);
    CHECK(c.y() <= domain.hi.y() + 1e-12);
    CHECK(in_power_cell(c, static_cast<int>(i), points, weights));
  }
}

TEST_CASE("power cells: areas tile the domain, centroids inside their cells") {
  const auto points = random_points(400, kDomain, 7);
  SUBCASE("Voronoi") { check_tiling(points, std::vector<double>(points.size(), 0.0), kDomain); }
  SUBCASE("random weights") {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1e-3, 1e-3);
    std::vector<double> w;
    for (std::size_t i = 0; i < points.size(); ++i) w.push_back(u(rng));
    check_tiling(points, w, kDomain);
  }
}

TEST_CASE("power cells: degenerate configurations") {
  SUBCASE("collinear points") {
    std::vector<Eigen::Vector2d> points;
    for (int k = 0; k < 20; ++k) points.emplace_back(-0.15 + 1.4 * k / 19.0, 0.4);
    check_tiling(points, std::vector<double>(points.size(), 0.0), kDomain);
    const PowerCells cells = compute_power_cells(points, std::vector<double>(points.size(), 0.0), kDomain, false);
    for (double a : cells.areas) CHECK(a > 0);
  }
  SUBCASE("co-circular grid points") {
    std::vector<Eigen::Vector2d> points;
    for (int a = 0; a < 12; ++a)
      for (int b = 0; b < 9; ++b) points.emplace_back(-0.2 + 1.5 * (a + 0.5) / 12, -0.1 + (b + 0.5) / 9);
    check_tiling(points, std::vector<double>(points.size(), 0.0), kDomain);
    const PowerCells cells = compute_power_cells(points, std::vector<double>(points.size(), 0.0), kDomain, false);
    for (double a : cells.areas) CHECK(a == doctest::Approx(kDomain.area() / points.size()).epsilon(1e-9));
  }
  SUBCASE("points on the domain border and corners") {
    std::vector<Eigen::Vector2d> points;
    for (int c = 0; c < 4; ++c) points.push_back(kDomain.corner(c));
    for (int k = 1; k < 6; ++k) {
      const double t = k / 6.0;
      points.emplace_back(kDomain.lo.x() + t * kDomain.width(), kDomain.lo.y());
      points.emplace_back(kDomain.lo.x() + t * kDomain.width(), kDomain.hi.y());
      points.emplace_back(kDomain.lo.x(), kDomain.lo.y() + t * kDomain.height());
      points.emplace_back(kDomain.hi.x(), kDomain.lo.y() + t * kDomain.height());
    }
    for (const auto& p : random_points(30, kDomain, 11)) points.push_back(p);
    check_tiling(points, std::vector<double>(points.size(), 0.0), kDomain);
  }
  SUBCASE("single point") {
    const PowerCells cells = compute_power_cells({{0.5, 0.5}}, {0.0}, kDomain, true);
    CHECK(cells.areas[0] == doctest::Approx(kDomain.area()));
    CHECK(cells.centroids[0].isApprox(kDomain.center()));
  }
}

TEST_CASE("power cells: near-degenerate power tests (filtered predicate falls back to exact)") {
  // A co-circular grid far from the origin with weights perturbed at the rounding level: almost
  // every power test is within the floating-point filter's error bound.
  const Box2 far{{1000.0, 2000.0}, {1001.5, 2001.0}};
  std::vector<Eigen::Vector2d> points;
  for (int a = 0; a < 15; ++a)
    for (int b = 0; b < 10; ++b) points.emplace_back(far.lo.x() + 1.5 * (a + 0.5) / 15, far.lo.y() + (b + 0.5) / 10);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1e-15, 1e-15);
  std::vector<double> w;
  for (std::size_t i = 0; i < points.size(); ++i) w.push_back(u(rng));
  check_tiling(points, w, far);
  const PowerCells cells = compute_power_cells(points, w, far, false);
  for (double a : cells.areas) CHECK(a == doctest::Approx(far.area() / points.size()).epsilon(1e-6));
}

// The engine reaches the next weights by flipping its previous triangulation when it can; the
// result must be the one a fresh triangulation gives, bit for bit.
void check_flip_update(const std::vector<Eigen::Vector2d>& points, const std::vector<std::vector<double>>& sequence) {
  detail::PowerDiagramEngine reused(points, kDomain);
  detail::PowerEvaluation a, b;
  for (const auto& w : sequence) {
    reused.evaluate(w, a);
    detail::PowerDiagramEngine fresh(points, kDomain);
    fresh.evaluate(w, b);
    CHECK(a.hidden_points == b.hidden_points);
    CHECK(a.offsets == b.offsets);
    CHECK(a.neighbours == b.neighbours);
    CHECK(a.areas == b.areas);
    CHECK(a.coefficients == b.coefficients);
  }
}

TEST_CASE("power cells: flip updates give the rebuilt triangulation") {
  std::mt19937 rng(21);
  SUBCASE("random points, shrinking random weights, then a hidden point and back") {
    const auto points = random_points(600, kDomain, 22);
    std::vector<std::vector<double>> sequence;
    for (double scale : {0.0, 4e-3, 2e-3, 1e-3, 1e-4, 1e-6, 0.0}) {
      std::uniform_real_distribution<double> u(-scale, scale);
      std::vector<double> w;
      for (std::size_t i = 0; i < points.size(); ++i) w.push_back(scale > 0 ? u(rng) : 0.0);
      sequence.push_back(w);
    }
    std::vector<double> heavy(points.size(), 0.0);
    heavy[17] = 0.05;  // hides its neighbours
    sequence.push_back(heavy);
    sequence.push_back(std::vector<double>(points.size(), 0.0));
    check_flip_update(points, sequence);
  }
  SUBCASE("enough points for the edge tests to run in several parallel blocks") {
    // Smooth weights, as Newton steps give: random ones hide some of the many tiny cells.
    const auto points = random_points(12000, kDomain, 25);
    std::vector<std::vector<double>> sequence;
    for (double scale : {0.0, 4e-5, 2e-5, 1e-5}) {
      std::vector<double> w;
      for (const Eigen::Vector2d& p : points) w.push_back(scale * std::sin(7 * p.x()) * std::cos(5 * p.y()));
      sequence.push_back(w);
    }
    check_flip_update(points, sequence);
  }
  SUBCASE("co-circular grid with points on the domain sides") {
    std::vector<Eigen::Vector2d> points;
    for (int a = 0; a <= 12; ++a)
      for (int b = 0; b <= 8; ++b) points.emplace_back(kDomain.lo.x() + kDomain.width() * a / 12, kDomain.lo.y() + kDomain.height() * b / 8);
    std::vector<std::vector<double>> sequence(1, std::vector<double>(points.size(), 0.0));
    std::uniform_real_distribution<double> u(-1e-3, 1e-3);
    for (int k = 0; k < 3; ++k) {
      std::vector<double> w;
      for (std::size_t i = 0; i < points.size(); ++i) w.push_back(u(rng));
      sequence.push_back(w);
    }
    sequence.push_back(std::vector<double>(points.size(), 0.0));
    check_flip_update(points, sequence);
  }
}

TEST_CASE("power cells: after a trial that hides a point, the next weights are reached by flips") {
  const auto points = random_points(600, kDomain, 23);
  std::mt19937 rng(24);
  std::uniform_real_distribution<double> u(-1e-4, 1e-4);  // well below a cell's squared size
  std::vector<double> start, nearby;
  for (std::size_t i = 0; i < points.size(); ++i) {
    start.push_back(u(rng));
    nearby.push_back(start.back() + 1e-2 * u(rng));
  }
  std::vector<double> heavy = start;
  heavy[17] = 0.05;  // hides its neighbours
  detail::PowerDiagramEngine engine(points, kDomain);
  detail::PowerEvaluation e, fresh_evaluation;
  engine.evaluate(start, e);
  CHECK(e.hidden_points == 0);
  engine.evaluate(heavy, e, /*reject_hidden=*/true);
  CHECK(e.hidden_points > 0);
  // The flips get stuck at a quad whose reflex corner is hidden: proof enough, no rebuild.
  const int rebuilds = engine.rebuilds();
  CHECK(rebuilds == 1);
  {
    detail::PowerDiagramEngine reference(points, kDomain);
    reference.evaluate(heavy, fresh_evaluation);
    CHECK(fresh_evaluation.hidden_points > 0);
  }
  engine.evaluate(nearby, e);
  CHECK(engine.rebuilds() == rebuilds);
  detail::PowerDiagramEngine fresh(points, kDomain);
  fresh.evaluate(nearby, fresh_evaluation);
  CHECK(e.hidden_points == 0);
  CHECK(e.neighbours == fresh_evaluation.neighbours);
  CHECK(e.areas == fresh_evaluation.areas);
  CHECK(e.coefficients == fresh_evaluation.coefficients);

  // Rounds of long trial steps (flips, then a hidden point or a stuck flip) and short accepted
  // ones: the undone flips must leave exactly the triangulation they started from. (This did not
  // catch undo by recorded faces, which a flip may swap; "strongly non-uniform masses" below did,
  // in about one run in three.)
  std::vector<double> w = nearby;
  int hiding_trials = 0;
  for (int round = 0; round < 24; ++round) {
    const double scale = 2.0 + round;
    std::vector<double> trial = w, next = w;
    for (std::size_t i = 0; i < points.size(); ++i) {
      trial[i] += scale * u(rng);
      next[i] += u(rng);
    }
    engine.evaluate(trial, e, /*reject_hidden=*/true);
    hiding_trials += e.hidden_points > 0;
    detail::PowerDiagramEngine trial_reference(points, kDomain);
    trial_reference.evaluate(trial, fresh_evaluation);
    CHECK((e.hidden_points > 0) == (fresh_evaluation.hidden_points > 0));  // a proven hidden point is one
    engine.evaluate(next, e);
    detail::PowerDiagramEngine reference(points, kDomain);
    reference.evaluate(next, fresh_evaluation);
    CHECK(e.neighbours == fresh_evaluation.neighbours);
    CHECK(e.areas == fresh_evaluation.areas);
    w = next;
  }
  CHECK(hiding_trials >= 3);
}

TEST_CASE("power cells: a point hidden by a heavy neighbour is an empty cell") {
  std::vector<Eigen::Vector2d> points = {{0.5, 0.4}, {0.51, 0.4}, {0.0, 0.0}, {1.0, 0.8}, {0.0, 0.8}, {1.0, 0.0}};
  std::vector<double> w(points.size(), 0.0);
  w[1] = 0.5;  // point 0 lies deep inside point 1's power disc
  const PowerCells cells = compute_power_cells(points, w, kDomain, false);
  CHECK(cells.empty_cells >= 1);
  CHECK(cells.areas[0] == 0.0);
  CHECK(std::abs(sum(cells.areas) - kDomain.area()) <= 1e-12 * kDomain.area());
}

TEST_CASE("power cells: the Jacobian matches finite differences of the areas") {
  const auto points = random_points(40, kDomain, 5);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-2e-3, 2e-3);
  std::vector<double> w;
  for (std::size_t i = 0; i < points.size(); ++i) w.push_back(u(rng));
  const testing::JacobianCheck check = testing::check_area_jacobian(points, w, kDomain);
  CHECK(check.worst_error <= 1e-5 * check.max_diagonal);
}

void check_solution(const OtProblem& problem, const OtResult& result, double tolerance) {
  const double worst = testing::check_ot_solution(problem, result, tolerance);
  CHECK(result.trace.back().max_rel_error == doctest::Approx(worst).epsilon(1e-6));
}

TEST_CASE("solve_semi_discrete_ot: converges on uniform masses") {
  OtProblem problem{kDomain, random_points(500, kDomain, 1), {}};
  problem.masses.assign(problem.points.size(), 1.0);
  OtOptions options;
  options.tolerance = 1e-6;
  const OtResult result = solve_semi_discrete_ot(problem, options);
  check_solution(problem, result, options.tolerance);
  CHECK(result.evaluations >= static_cast<int>(result.trace.size()));
}

TEST_CASE("solve_semi_discrete_ot: converges on strongly non-uniform masses") {
  OtProblem problem{kDomain, random_points(1500, kDomain, 2), {}};
  problem.masses = bump_masses(problem.points, kDomain, 2e4);
  OtOptions options;
  options.tolerance = 1e-6;
  int hook_calls = 0, progress_calls = 0;
  const OtResult result = solve_semi_discrete_ot(
      problem, options, [&](const ProgressEvent& e) { progress_calls += e.stage == "ot"; }, {},
      [&](const OtIteration& it, const std::vector<Eigen::Vector2d>& centroids, const std::vector<double>&) {
        ++hook_calls;
        CHECK(it.iteration == hook_calls);
        CHECK(centroids.size() == problem.points.size());
      });
  check_solution(problem, result, options.tolerance);
  CHECK(hook_calls == static_cast<int>(result.trace.size()));
  CHECK(progress_calls >= hook_calls);
  CHECK(result.initial_max_rel_error > 1.0);
  for (const auto& it : result.trace) {
    CHECK(it.step > 0);
    CHECK(it.step <= 1);
    CHECK(it.min_cell_over_target > 0);
  }
}

TEST_CASE("multilevel: coarsening keeps every mass, coarse points are their own nearest") {
  const auto points = random_points(4000, kDomain, 12);
  const auto masses = bump_masses(points, kDomain, 50.0);
  const detail::CoarseLevel level = detail::coarsen(points, masses, 8);
  CHECK(level.points.size() == 500);
  REQUIRE(level.picked.size() == level.points.size());
  REQUIRE(level.parent.size() == points.size());
  CHECK(sum(level.masses) == doctest::Approx(sum(masses)).epsilon(1e-12));
  for (std::size_t c = 0; c < level.points.size(); ++c) {
    CHECK(points[level.picked[c]] == level.points[c]);
    CHECK(level.parent[level.picked[c]] == static_cast<int>(c));
    CHECK(level.masses[c] >= masses[level.picked[c]]);
  }
  // The parent is the nearest coarse point (checked by brute force on a sample).
  for (std::size_t i = 0; i < points.size(); i += 37) {
    double best = HUGE_VAL;
    for (const auto& c : level.points) best = std::min(best, (c - points[i]).squaredNorm());
    CHECK((level.points[level.parent[i]] - points[i]).squaredNorm() == doctest::Approx(best));
  }
}

TEST_CASE("multilevel: the prolongation reproduces quadratic weights") {
  const auto points = random_points(3000, kDomain, 13);
  const detail::CoarseLevel level = detail::coarsen(points, std::vector<double>(points.size(), 1.0), 8);
  auto quadratic = [](const Eigen::Vector2d& y) { return 0.3 - 0.2 * y.x() + 0.7 * y.y() + 0.4 * y.x() * y.x() - 0.25 * y.x() * y.y() + 0.1 * y.y() * y.y(); };
  std::vector<double> wc;
  for (const auto& y : level.points) wc.push_back(quadratic(y));
  // Coarse neighbour graph: the regular triangulation of the coarse points.
  detail::PowerDiagramEngine engine(level.points, kDomain);
  detail::PowerEvaluation evaluation;
  engine.evaluate(wc, evaluation);
  const auto wf = detail::prolong_weights(level.points, wc, evaluation.offsets, evaluation.neighbours, points, level.parent);
  REQUIRE(wf.size() == points.size());
  double worst = 0;
  for (std::size_t i = 0; i < points.size(); ++i) worst = std::max(worst, std::abs(wf[i] - quadratic(points[i])));
  CHECK(worst <= 1e-10);
}

TEST_CASE("solve_semi_discrete_ot: multilevel start converges and reports its levels") {
  OtProblem problem{kDomain, random_points(4000, kDomain, 14), {}};
  problem.masses = bump_masses(problem.points, kDomain, 100.0);
  OtOptions options;
  options.tolerance = 1e-6;
  options.multilevel = true;
  options.coarsest_points = 250;
  const OtResult result = solve_semi_discrete_ot(problem, options);
  check_solution(problem, result, options.tolerance);
  REQUIRE(result.levels.size() == 2);
  CHECK(result.levels[0].points == 500);
  CHECK(result.levels[1].points == 4000);
  CHECK(result.levels[1].iterations == static_cast<int>(result.trace.size()));
  CHECK(result.levels[0].evaluations + result.levels[1].evaluations == result.evaluations);
  CHECK(result.levels[1].initial_max_rel_error == result.initial_max_rel_error);
  for (const auto& level : result.levels) {
    CHECK(level.blend >= 0);
    CHECK(level.blend <= 1);
  }
}

TEST_CASE("solve_semi_discrete_ot: refuses bad problems") {
  OtProblem problem{kDomain, {{0.1, 0.1}, {0.5, 0.5}, {0.9, 0.2}, {0.5, 0.5}}, {1, 1, 1, 1}};
  SUBCASE("duplicate points name both indices") {
    try {
      solve_semi_discrete_ot(problem);
      FAIL("no error");
    } catch (const InputError& e) {
      CHECK(e.code() == "ot-duplicate-point");
      CHECK(std::string(e.what()).find("points 1 and 3") != std::string::npos);
    }
  }
  SUBCASE("point outside the domain") {
    problem.points[3] = {2.0, 0.5};
    CHECK_THROWS_AS(solve_semi_discrete_ot(problem), InputError);
  }
  SUBCASE("zero, negative and NaN masses name the index") {
    problem.points[3] = {0.7, 0.7};
    for (double bad : {0.0, -1.0, std::nan("")}) {
      problem.masses[2] = bad;
      try {
        solve_semi_discrete_ot(problem);
        FAIL("no error");
      } catch (const InputError& e) {
        CHECK(e.code() == "ot-bad-mass");
        CHECK(std::string(e.what()).find("mass 2") != std::string::npos);
      }
    }
  }
  SUBCASE("empty problem and size mismatch") {
    CHECK_THROWS_AS(solve_semi_discrete_ot(OtProblem{kDomain, {}, {}}), InputError);
    problem.masses.pop_back();
    CHECK_THROWS_AS(solve_semi_discrete_ot(problem), InputError);
  }
}

TEST_CASE("solve_semi_discrete_ot: a stop request throws Cancelled") {
  OtProblem problem{kDomain, random_points(300, kDomain, 4), {}};
  problem.masses = bump_masses(problem.points, kDomain, 1e3);
  std::stop_source stop;
  OtOptions options;
  options.tolerance = 1e-9;
  CHECK_THROWS_AS(solve_semi_discrete_ot(problem, options, {}, stop.get_token(),
                                         [&](const OtIteration&, const std::vector<Eigen::Vector2d>&, const std::vector<double>&) {
                                           stop.request_stop();
                                         }),
                  Cancelled);
}

TEST_CASE("solve_semi_discrete_ot: max_iterations returns unconverged") {
  OtProblem problem{kDomain, random_points(300, kDomain, 8), {}};
  problem.masses = bump_masses(problem.points, kDomain, 1e3);
  OtOptions options;
  options.max_iterations = 1;
  options.tolerance = 1e-12;
  const OtResult result = solve_semi_discrete_ot(problem, options);
  CHECK_FALSE(result.converged);
  CHECK(result.trace.size() == 1);
}

// max_i |(J d - rhs)_i| / nu_i over the first n-1 rows, J from the engine's full Jacobian.
double max_relative_residual(const detail::PowerEvaluation& e, const std::vector<double>& d,
                             const std::vector<double>& rhs, const std::vector<double>& nu) {
  const Eigen::SparseMatrix<double> jacobian = detail::assemble_area_jacobian(e);
  const Eigen::VectorXd jd = jacobian * Eigen::Map<const Eigen::VectorXd>(d.data(), static_cast<Eigen::Index>(d.size()));
  double worst = 0;
  for (std::size_t i = 0; i + 1 < d.size(); ++i) worst = std::max(worst, std::abs(jd[static_cast<Eigen::Index>(i)] - rhs[i]) / nu[i]);
  return worst;
}

TEST_CASE("newton system: PCG with a frozen factor meets the requested accuracy, else it factorises") {
  const auto points = random_points(2000, kDomain, 21);
  const std::vector<double> nu(points.size(), kDomain.area() / static_cast<double>(points.size()));
  detail::PowerDiagramEngine engine(points, kDomain);
  detail::PowerEvaluation first, second;
  std::vector<double> w(points.size(), 0.0);
  engine.evaluate(w, first);
  REQUIRE(first.empty_cells == 0);
  // A nearby Jacobian: a mildly anisotropic weight field (|y|^2 - w stays convex, so no cell
  // empties) flips edges and changes the coefficients.
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = 0.02 * points[i].x() * points[i].x();
  engine.evaluate(w, second);
  REQUIRE(second.empty_cells == 0);
  std::vector<double> rhs(points.size());
  for (std::size_t i = 0; i < rhs.size(); ++i) rhs[i] = nu[i] - second.areas[i];

  detail::NewtonSystem system(/*frozen_factor=*/true);
  std::vector<double> d;
  REQUIRE(system.solve(first, rhs, nu, {}, d));  // no accuracy given: factorises
  CHECK_FALSE(system.last_was_pcg());
  CHECK(system.stats().factorizations == 1);
  CHECK(max_relative_residual(first, d, rhs, nu) <= 1e-9);

  detail::NewtonSystem::Accuracy accuracy;
  accuracy.max_relative = 1e-6;
  REQUIRE(system.solve(second, rhs, nu, accuracy, d));
  CHECK(system.last_was_pcg());
  CHECK(system.stats().factorizations == 1);
  CHECK(system.stats().pcg_iterations >= 1);
  CHECK(d.back() == 0.0);
  CHECK(max_relative_residual(second, d, rhs, nu) <= 1e-6);

  system.refactorize_next();
  REQUIRE(system.solve(second, rhs, nu, accuracy, d));
  CHECK_FALSE(system.last_was_pcg());
  CHECK(system.stats().factorizations == 2);
  // The flipped edges changed the pattern: one analysis per pattern.
  CHECK(system.stats().analyses == 2);
  system.refactorize_next();
  REQUIRE(system.solve(second, rhs, nu, accuracy, d));
  CHECK(system.stats().factorizations == 3);
  CHECK(system.stats().analyses == 2);  // the same pattern keeps its analysis
  // A PCG solve rounds the factor's values to float in place; the next factorisation on the same
  // analysis must compute exact double values again.
  REQUIRE(system.solve(second, rhs, nu, accuracy, d));
  CHECK(system.last_was_pcg());
  system.refactorize_next();
  REQUIRE(system.solve(second, rhs, nu, accuracy, d));
  CHECK_FALSE(system.last_was_pcg());
  CHECK(system.stats().analyses == 2);
  CHECK(max_relative_residual(second, d, rhs, nu) <= 1e-9);
  CHECK(max_relative_residual(second, d, rhs, nu) <= 1e-9);

  detail::NewtonSystem direct(/*frozen_factor=*/false);
  REQUIRE(direct.solve(first, rhs, nu, {}, d));
  REQUIRE(direct.solve(second, rhs, nu, accuracy, d));
  CHECK_FALSE(direct.last_was_pcg());
  CHECK(direct.stats().pcg_solves == 0);
}

TEST_CASE("newton system: the float-rounded factor preconditions its own Jacobian to float accuracy") {
  // PCG's preconditioner is the factor with its values rounded to float and applied by our own
  // supernodal sweeps: on the matrix it was factorised from, it is the inverse up to float
  // rounding, so PCG meets a 1e-6 residual in one or two iterations; a wrong sweep (order,
  // permutation, a supernode's rows) would need many or fail.
  const auto points = random_points(5000, kDomain, 23);
  const std::vector<double> nu(points.size(), kDomain.area() / static_cast<double>(points.size()));
  detail::PowerDiagramEngine engine(points, kDomain);
  detail::PowerEvaluation evaluation;
  std::vector<double> w(points.size());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = 0.01 * points[i].y() * points[i].y();
  engine.evaluate(w, evaluation);
  REQUIRE(evaluation.empty_cells == 0);
  std::vector<double> rhs(points.size());
  for (std::size_t i = 0; i < rhs.size(); ++i) rhs[i] = nu[i] - evaluation.areas[i];
  detail::NewtonSystem system(/*frozen_factor=*/true);
  std::vector<double> d;
  REQUIRE(system.solve(evaluation, rhs, nu, {}, d));
  CHECK(max_relative_residual(evaluation, d, rhs, nu) <= 1e-9);
  detail::NewtonSystem::Accuracy accuracy;
  accuracy.max_relative = 1e-6;
  for (std::size_t i = 0; i < rhs.size(); ++i) rhs[i] = std::sin(0.1 * static_cast<double>(i)) * nu[i];
  REQUIRE(system.solve(evaluation, rhs, nu, accuracy, d));
  CHECK(system.last_was_pcg());
  CHECK(system.stats().factorizations == 1);
  CHECK(system.stats().pcg_iterations <= 2);
  CHECK(max_relative_residual(evaluation, d, rhs, nu) <= 1e-6);
}

TEST_CASE("solve_semi_discrete_ot: the frozen-factor PCG path gives the direct path's solution") {
  OtProblem problem{kDomain, random_points(3000, kDomain, 22), {}};
  problem.masses = bump_masses(problem.points, kDomain, 300.0);
  OtOptions options;
  options.tolerance = 1e-7;
  options.frozen_factor = false;
  const OtResult direct = solve_semi_discrete_ot(problem, options);
  options.frozen_factor = true;
  const OtResult pcg = solve_semi_discrete_ot(problem, options);
  check_solution(problem, direct, options.tolerance);
  check_solution(problem, pcg, options.tolerance);
  CHECK(direct.pcg_solves == 0);
  CHECK(direct.factorizations == static_cast<int>(direct.trace.size()));
  CHECK(pcg.pcg_solves > 0);
  CHECK(pcg.factorizations + pcg.pcg_solves == static_cast<int>(pcg.trace.size()));
  CHECK(pcg.factorizations < direct.factorizations);
  // Both fix the last weight at its start value 0, so the weights agree without a shift: the
  // areas match to 1e-7 relative, and dA/dw ~ (cell perimeter / spacing), so the weights to about
  // 1e-7 x (mean cell area).
  REQUIRE(pcg.weights.size() == direct.weights.size());
  const double mean_area = kDomain.area() / static_cast<double>(problem.points.size());
  double worst = 0;
  for (std::size_t i = 0; i < pcg.weights.size(); ++i) worst = std::max(worst, std::abs(pcg.weights[i] - direct.weights[i]));
  CHECK(worst <= 1e-5 * mean_area);
}

TEST_CASE("ot problem file: round trip and parse errors") {
  OtProblem problem{kDomain, random_points(50, kDomain, 6), {}};
  problem.masses = bump_masses(problem.points, kDomain, 1e4);
  const OtProblem back = parse_ot_problem(format_ot_problem(problem), "memory");
  CHECK(back.domain.bounds().lo == problem.domain.bounds().lo);
  CHECK(back.domain.bounds().hi == problem.domain.bounds().hi);
  CHECK(back.points == problem.points);
  CHECK(back.masses == problem.masses);

  try {
    parse_ot_problem("0 0 1 1\n0.5 0.5 1\n0.2 x 1\n", "p.txt");
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK(e.code() == "parse-error");
    CHECK(std::string(e.what()).find("p.txt:3") != std::string::npos);
  }
  CHECK_THROWS_AS(parse_ot_problem("0 0 1\n", "p.txt"), InputError);
  CHECK_THROWS_AS(parse_ot_problem("0 0 1 1\n0.5 0.5 1 7\n", "p.txt"), InputError);
  CHECK_THROWS_AS(parse_ot_problem("", "p.txt"), InputError);
  CHECK_THROWS_AS(read_ot_problem("/nonexistent/problem.txt"), InputError);
}

}  // namespace
}  // namespace otquad
