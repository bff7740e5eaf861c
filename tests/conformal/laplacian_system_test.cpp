#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/common/errors.h"
#include "core/conformal/cetm_newton.h"
#include "core/conformal/laplacian_system.h"
#include "core/conformal/refine.h"
#include "core/mesh/topology.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;
using namespace otquad::conformal_detail;

namespace {

// A graph Laplacian with distinct positive weights (one vertex fixed, so positive definite).
void fill(LaplacianSystem& system, const EdgeTopology& topology) {
  system.clear();
  for (size_t e = 0; e < topology.edge_vertices.size(); ++e)
    system.add_edge(static_cast<int>(e), 1.0 + 0.01 * static_cast<double>(e % 7));
}

bool is_permutation_of_columns(const std::vector<int>& ordering, int size) {
  std::vector<int> sorted = ordering;
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> identity(size);
  std::iota(identity.begin(), identity.end(), 0);
  return sorted == identity;
}

}  // namespace

TEST_CASE("LaplacianSystem: a refined mesh's system solves the same with the old ordering extended") {
  TriMesh mesh = testing::grid_mesh(12, 9, 1.5, 1.0);
  const EdgeTopology before = build_edge_topology(mesh);
  const auto first = make_cetm_system(mesh, before, 0);
  fill(*first, before);
  REQUIRE(first->ordering().empty());
  REQUIRE(first->factorize() == 0.0);
  REQUIRE(is_permutation_of_columns(first->ordering(), first->size()));

  // Two interior edges split: the new vertices take the last columns.
  const int a = 5 * 13 + 6, b = a + 1, c = a + 13;
  split_edges(mesh, {{a, b, 0.3}, {a, c, 0.5}}, nullptr);
  REQUIRE(mesh.num_vertices() == 13 * 10 + 2);
  const EdgeTopology after = build_edge_topology(mesh);
  std::vector<int> extended = first->ordering();
  for (int col = static_cast<int>(extended.size()); col < mesh.num_vertices() - 1; ++col) extended.push_back(col);

  const auto given = make_cetm_system(mesh, after, 0, extended);
  const auto own = make_cetm_system(mesh, after, 0);
  fill(*given, after);
  fill(*own, after);
  REQUIRE(given->factorize() == 0.0);
  REQUIRE(own->factorize() == 0.0);
  CHECK(is_permutation_of_columns(given->ordering(), given->size()));

  Eigen::VectorXd rhs(given->size());
  for (int i = 0; i < rhs.size(); ++i) rhs[i] = std::sin(0.37 * i);
  const Eigen::VectorXd x_given = given->solve(rhs), x_own = own->solve(rhs);
  CHECK((given->multiply(x_given) - rhs).norm() < 1e-10 * rhs.norm());
  CHECK((x_given - x_own).norm() < 1e-10 * x_own.norm());
}

TEST_CASE("LaplacianSystem: an ordering of the wrong size is ignored") {
  const TriMesh mesh = testing::grid_mesh(6, 5, 1.0, 1.0);
  const EdgeTopology topology = build_edge_topology(mesh);
  const auto system = make_cetm_system(mesh, topology, 0, {0, 1, 2});
  fill(*system, topology);
  REQUIRE(system->factorize() == 0.0);
  CHECK(is_permutation_of_columns(system->ordering(), system->size()));
  const Eigen::VectorXd rhs = Eigen::VectorXd::Ones(system->size());
  CHECK((system->multiply(system->solve(rhs)) - rhs).norm() < 1e-10 * rhs.norm());
}

namespace {

// Weights that depend on the edge's endpoints only, so an edge a refinement keeps keeps its weight.
void fill_by_endpoints(LaplacianSystem& system, const EdgeTopology& topology, double scale) {
  system.clear();
  for (size_t e = 0; e < topology.edge_vertices.size(); ++e) {
    const auto [a, b] = topology.edge_vertices[e];
    system.add_edge(static_cast<int>(e), scale * (1.0 + 0.01 * ((7 * std::min(a, b) + 13 * std::max(a, b)) % 11)));
  }
}

}  // namespace

TEST_CASE("LaplacianSystem: a refined system preconditioned by the coarse factor") {
  TriMesh mesh = testing::grid_mesh(12, 9, 1.5, 1.0);
  const EdgeTopology before = build_edge_topology(mesh);
  std::unique_ptr<LaplacianSystem> coarse = make_cetm_system(mesh, before, 0);
  fill_by_endpoints(*coarse, before, 1.0);

  const int a = 5 * 13 + 6, b = a + 1, c = a + 13;
  split_edges(mesh, {{a, b, 0.3}, {a, c, 0.5}}, nullptr);
  const EdgeTopology after = build_edge_topology(mesh);
  Eigen::VectorXd rhs(coarse->size() + 2);
  for (int i = 0; i < rhs.size(); ++i) rhs[i] = std::sin(0.37 * i);

  SUBCASE("without a coarse factorization there is nothing to borrow") {
    const auto refined = make_cetm_system(mesh, after, 0);
    CHECK(!refined->borrow_factorization(coarse));
    CHECK(coarse != nullptr);
    CHECK(!refined->has_factorization());
  }
  SUBCASE("a factor of the coarse values: the corrected preconditioner is the refined matrix's inverse") {
    REQUIRE(coarse->factorize() == 0.0);
    const auto refined = make_cetm_system(mesh, after, 0);
    fill_by_endpoints(*refined, after, 1.0);
    REQUIRE(refined->borrow_factorization(coarse));
    CHECK(coarse == nullptr);
    CHECK(refined->has_factorization());
    Eigen::VectorXd x;
    int iterations = -1;
    REQUIRE(refined->solve_preconditioned(rhs, x, 1e-11, 20, &iterations));
    CHECK(iterations <= 1);
    CHECK((refined->multiply(x) - rhs).norm() < 1e-10 * rhs.norm());
  }
  SUBCASE("a stale coarse factor still preconditions, and factorize() replaces it") {
    REQUIRE(coarse->factorize() == 0.0);
    fill_by_endpoints(*coarse, before, 1.3);  // values moved on since the factorization
    const auto refined = make_cetm_system(mesh, after, 0);
    fill_by_endpoints(*refined, after, 1.3);
    REQUIRE(refined->borrow_factorization(coarse));
    Eigen::VectorXd x;
    int iterations = -1;
    REQUIRE(refined->solve_preconditioned(rhs, x, 1e-10, 20, &iterations));
    CHECK(iterations > 1);
    CHECK((refined->multiply(x) - rhs).norm() < 1e-9 * rhs.norm());
    REQUIRE(refined->factorize() == 0.0);
    CHECK((refined->multiply(refined->solve(rhs)) - rhs).norm() < 1e-10 * rhs.norm());
  }
}

TEST_CASE("LaplacianSystem: with the boundary ordered last, the factor's leading block solves the interior system") {
  for (const bool ear : {false, true}) {
    CAPTURE(ear);
    TriMesh mesh = testing::grid_mesh(9, 7, 1.5, 1.0);
    if (ear) {
      // A triangle on the boundary whose vertices are all boundary vertices: the new one has no
      // interior neighbour, the case CHOLMOD's postordering moves forward.
      const int v = static_cast<int>(mesh.positions.size());
      mesh.positions.push_back({0.5 * 1.5 / 9, -0.2, 0.0});
      mesh.faces.push_back({1, 0, v});
    }
    const EdgeTopology topology = build_edge_topology(mesh);
    const std::vector<int> loop = boundary_loop(mesh);
    REQUIRE(loop.size() > 4);
    std::vector<char> on_boundary(mesh.num_vertices(), 0);
    for (int v : loop) on_boundary[v] = 1;
    const auto system = make_cetm_system(mesh, topology, loop[0]);
    system->analyse_pattern_with_last(on_boundary);
    fill(*system, topology);
    Eigen::VectorXd rhs(system->size());
    for (int i = 0; i < rhs.size(); ++i) rhs[i] = std::cos(0.41 * i);
    Eigen::VectorXd x;
    CHECK_FALSE(system->solve_leading(rhs, x));  // not factorized yet
    REQUIRE(system->factorize() == 0.0);
    REQUIRE(system->solve_leading(rhs, x));
    // Interior rows of A x equal rhs; boundary unknowns are zero.
    const Eigen::VectorXd ax = system->multiply(x);
    double worst = 0;
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      const int c = system->column()[v];
      if (c < 0) continue;
      if (on_boundary[v]) CHECK(x[c] == 0.0);
      else worst = std::max(worst, std::abs(ax[c] - rhs[c]));
    }
    CHECK(worst < 1e-10 * rhs.norm());
    // The whole system still solves exactly with the same factorization.
    CHECK((system->multiply(system->solve(rhs)) - rhs).norm() < 1e-10 * rhs.norm());
    // PCG on changed values rounds the factor to float: no exact leading solve after that.
    fill_by_endpoints(*system, topology, 1.5);
    Eigen::VectorXd y;
    REQUIRE(system->solve_preconditioned(rhs, y, 1e-10, 100));
    CHECK_FALSE(system->solve_leading(rhs, x));
  }
  // A system analysed without the constraint has no leading block to offer.
  const TriMesh mesh = testing::grid_mesh(6, 5, 1.0, 1.0);
  const EdgeTopology topology = build_edge_topology(mesh);
  const auto plain = make_cetm_system(mesh, topology, 0);
  fill(*plain, topology);
  REQUIRE(plain->factorize() == 0.0);
  Eigen::VectorXd x;
  CHECK_FALSE(plain->solve_leading(Eigen::VectorXd::Ones(plain->size()), x));
}

TEST_CASE("LaplacianSystem: PCG runs on the float-rounded factor, exact solves need a fresh factorization") {
  const TriMesh mesh = testing::grid_mesh(30, 25, 1.5, 1.0);
  const EdgeTopology topology = build_edge_topology(mesh);
  const auto system = make_cetm_system(mesh, topology, 0);
  fill_by_endpoints(*system, topology, 1.0);
  REQUIRE(system->factorize() == 0.0);
  Eigen::VectorXd rhs(system->size());
  for (int i = 0; i < rhs.size(); ++i) rhs[i] = std::sin(0.37 * i);

  // A factor of these very values: the first solve is CHOLMOD's exact one, no iteration.
  Eigen::VectorXd x;
  int iterations = -1;
  REQUIRE(system->solve_preconditioned(rhs, x, 1e-12, 20, &iterations));
  CHECK(iterations == 0);
  CHECK((system->multiply(x) - rhs).norm() < 1e-12 * rhs.norm());

  // Values moved on: PCG iterates with the rounded factor, to the asked tolerance.
  fill_by_endpoints(*system, topology, 1.0);
  for (int v = 0; v < mesh.num_vertices(); v += 7) system->add_diagonal(v, 0.3);
  REQUIRE(system->solve_preconditioned(rhs, x, 1e-11, 40, &iterations));
  CHECK(iterations > 1);
  CHECK((system->multiply(x) - rhs).norm() < 1e-11 * rhs.norm());
  CHECK_THROWS_AS((void)system->solve(rhs), SolverError);
  CHECK_THROWS_AS((void)system->solve(Eigen::MatrixXd(rhs)), SolverError);

  REQUIRE(system->factorize() == 0.0);
  CHECK((system->multiply(system->solve(rhs)) - rhs).norm() < 1e-12 * rhs.norm());
}

TEST_CASE("LaplacianSystem: a failed factorization into the lent values leaves the system usable") {
  const TriMesh mesh = testing::grid_mesh(20, 15, 1.5, 1.0);
  const EdgeTopology topology = build_edge_topology(mesh);
  const auto system = make_cetm_system(mesh, topology, 0);
  fill_by_endpoints(*system, topology, 1.0);
  for (int v = 1; v < mesh.num_vertices(); v += 3) system->add_diagonal(v, -3.0);  // indefinite
  CHECK(system->factorize() != 0.0);
  fill_by_endpoints(*system, topology, 1.0);
  REQUIRE(system->factorize() == 0.0);
  Eigen::VectorXd rhs = Eigen::VectorXd::LinSpaced(system->size(), -1.0, 1.0);
  CHECK((system->multiply(system->solve(rhs)) - rhs).norm() < 1e-12 * rhs.norm());
}
