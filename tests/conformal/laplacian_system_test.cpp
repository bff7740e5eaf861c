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

TEST_CASE("LaplacianSystem: the directly built pattern holds every entry where setFromTriplets puts it") {
  // add_edge writes through the positions found in the pattern: a wrong or unsorted pattern
  // misplaces values, and the product then differs from the matrix assembled by Eigen.
  const TriMesh mesh = testing::disk_mesh(5);
  const EdgeTopology topology = build_edge_topology(mesh);
  const auto system = make_cetm_system(mesh, topology, boundary_loop(mesh)[0]);
  const auto& column = system->column();
  system->clear();
  std::vector<Eigen::Triplet<double>> triplets;
  for (size_t e = 0; e < topology.edge_vertices.size(); ++e) {
    const double w = 1.0 + 0.01 * static_cast<double>(e);
    system->add_edge(static_cast<int>(e), w);
    const int ca = column[topology.edge_vertices[e][0]], cb = column[topology.edge_vertices[e][1]];
    if (ca >= 0) triplets.emplace_back(ca, ca, w);
    if (cb >= 0) triplets.emplace_back(cb, cb, w);
    if (ca >= 0 && cb >= 0) triplets.emplace_back(std::max(ca, cb), std::min(ca, cb), -w);
  }
  Eigen::SparseMatrix<double> expected(system->size(), system->size());
  expected.setFromTriplets(triplets.begin(), triplets.end());
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(system->size(), -1.0, 2.0);
  const Eigen::VectorXd y = expected.selfadjointView<Eigen::Lower>() * x;
  CHECK((system->multiply(x) - y).cwiseAbs().maxCoeff() <= 1e-12 * y.cwiseAbs().maxCoeff());
}

TEST_CASE("LaplacianSystem: a refined mesh's system factorizes in the memory it takes over") {
  TriMesh mesh = testing::grid_mesh(12, 9, 1.5, 1.0);
  const EdgeTopology before = build_edge_topology(mesh);
  const auto first = make_cetm_system(mesh, before, 0);
  fill(*first, before);
  REQUIRE(first->factorize() == 0.0);
  Eigen::VectorXd x;
  REQUIRE(first->solve_preconditioned(Eigen::VectorXd::Ones(first->size()), x, 1e-12, 5));  // rounded to float

  const int a = 5 * 13 + 6;
  split_edges(mesh, {{a, a + 1, 0.3}, {a, a + 13, 0.5}}, nullptr);
  const EdgeTopology after = build_edge_topology(mesh);
  const auto refined = make_cetm_system(mesh, after, 0, extended_ordering(*first, 0, mesh.num_vertices()));
  const auto own = make_cetm_system(mesh, after, 0);
  refined->take_factor_memory(*first);
  CHECK_FALSE(first->has_factorization());
  fill(*refined, after);
  fill(*own, after);
  REQUIRE(refined->factorize() == 0.0);
  REQUIRE(own->factorize() == 0.0);
  Eigen::VectorXd rhs(refined->size());
  for (int i = 0; i < rhs.size(); ++i) rhs[i] = std::sin(0.37 * i);
  const Eigen::VectorXd x_refined = refined->solve(rhs);
  CHECK((x_refined - own->solve(rhs)).norm() < 1e-10 * x_refined.norm());

  // The old system analyses and factorizes again, in memory of its own.
  REQUIRE(first->factorize() == 0.0);
  const Eigen::VectorXd coarse_rhs = rhs.head(first->size());
  CHECK((first->multiply(first->solve(coarse_rhs)) - coarse_rhs).norm() < 1e-10 * coarse_rhs.norm());
  CHECK((refined->multiply(refined->solve(rhs)) - rhs).norm() < 1e-10 * rhs.norm());
}

TEST_CASE("extended_ordering: the old ordering with a few appended columns last; none past the cap") {
  const TriMesh mesh = testing::grid_mesh(12, 9, 1.5, 1.0);
  const EdgeTopology topology = build_edge_topology(mesh);
  const auto system = make_cetm_system(mesh, topology, 0);
  CHECK(extended_ordering(*system, 0, mesh.num_vertices() + 3).empty());  // never analysed
  fill(*system, topology);
  REQUIRE(system->factorize() == 0.0);
  const std::vector<int>& old = system->ordering();
  REQUIRE(static_cast<int>(old.size()) == mesh.num_vertices() - 1);

  const std::vector<int> few = extended_ordering(*system, 0, mesh.num_vertices() + 3);
  REQUIRE(few.size() == old.size() + 3);
  CHECK(std::equal(old.begin(), old.end(), few.begin()));
  for (int k = 0; k < 3; ++k) CHECK(few[old.size() + k] == static_cast<int>(old.size()) + k);
  CHECK(extended_ordering(*system, 1, mesh.num_vertices() + 3).empty());  // another fixed vertex
  CHECK(extended_ordering(*system, 0, mesh.num_vertices() + kMaxAppendedColumns).size() ==
        old.size() + kMaxAppendedColumns);
  CHECK(extended_ordering(*system, 0, mesh.num_vertices() + kMaxAppendedColumns + 1).empty());
}
