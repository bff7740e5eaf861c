#include "core/conformal/harmonic_fallback.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SparseLU>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/common/errors.h"
#include "core/conformal/laplacian_system.h"
#include "core/conformal/triangle_metric.h"

namespace otquad::conformal_detail {

namespace {

std::array<double, 3> face_lengths(const TriMesh& mesh, int f) {
  const auto& t = mesh.faces[f];
  std::array<double, 3> l;
  for (int k = 0; k < 3; ++k) l[k] = (mesh.positions[t[(k + 1) % 3]] - mesh.positions[t[(k + 2) % 3]]).norm();
  return l;
}

// Surface arc length from a side's first vertex to each of its vertices.
std::vector<double> arc_lengths(const TriMesh& mesh, const std::vector<int>& side) {
  std::vector<double> arc(side.size(), 0.0);
  for (size_t i = 1; i < side.size(); ++i)
    arc[i] = arc[i - 1] + (mesh.positions[side[i]] - mesh.positions[side[i - 1]]).norm();
  return arc;
}

// One harmonic coordinate: `low` side at 0, `high` side at 1, the others free. Returns the values
// and the Dirichlet energy sum_e w_e (x_a - x_b)^2.
std::pair<std::vector<double>, double> harmonic_coordinate(const TriMesh& mesh, const EdgeTopology& topology,
                                                           const std::vector<double>& weights,
                                                           const DiskSides& sides, int low, int high) {
  const int n = mesh.num_vertices();
  std::vector<double> value(n, 0.0);
  std::vector<int> column(n, 0);
  for (int v : sides.sides[low]) column[v] = -1;
  for (int v : sides.sides[high]) column[v] = -1, value[v] = 1.0;
  int next = 0;
  for (int v = 0; v < n; ++v)
    if (column[v] >= 0) column[v] = next++;
  LaplacianSystem system(topology.edge_vertices, column);
  system.clear();
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(system.size());
  for (size_t e = 0; e < weights.size(); ++e) {
    system.add_edge(static_cast<int>(e), weights[e]);
    const auto [a, b] = topology.edge_vertices[e];
    if (column[a] >= 0 && column[b] < 0) rhs[column[a]] += weights[e] * value[b];
    if (column[b] >= 0 && column[a] < 0) rhs[column[b]] += weights[e] * value[a];
  }
  if (system.factorize() < 0) throw SolverError("conformal", "harmonic fallback: Laplacian not positive definite");
  const Eigen::VectorXd x = system.solve(rhs);
  for (int v = 0; v < n; ++v)
    if (column[v] >= 0) value[v] = x[column[v]];
  double energy = 0;
  for (size_t e = 0; e < weights.size(); ++e) {
    const auto [a, b] = topology.edge_vertices[e];
    energy += weights[e] * (value[a] - value[b]) * (value[a] - value[b]);
  }
  return {std::move(value), energy};
}

}  // namespace

std::vector<double> clamped_cotan_weights(const TriMesh& mesh, const EdgeTopology& topology) {
  // Per face in parallel, then per edge from its (at most two) faces: a sum of two terms is the
  // same in either order, so the weights equal a serial scatter over the faces to the last bit.
  const int m = mesh.num_faces();
  std::vector<std::array<double, 3>> cot(m);
  tbb::parallel_for(tbb::blocked_range<int>(0, m, 8192), [&](const tbb::blocked_range<int>& range) {
    for (int f = range.begin(); f < range.end(); ++f) cot[f] = triangle_cotangents(face_lengths(mesh, f));
  });
  const int num_edges = static_cast<int>(topology.edge_vertices.size());
  std::vector<double> w(num_edges, 0.0);
  tbb::parallel_for(tbb::blocked_range<int>(0, num_edges, 8192), [&](const tbb::blocked_range<int>& range) {
    for (int e = range.begin(); e < range.end(); ++e)
      for (int f : topology.edge_faces[e]) {
        if (f < 0) continue;
        const auto& fe = topology.face_edges[f];
        for (int k = 0; k < 3; ++k)
          if (fe[k] == e) w[e] += 0.5 * cot[f][k];
      }
  });
  double mean = 0;
  for (double x : w) mean += std::abs(x);
  mean /= std::max<size_t>(w.size(), 1);
  const double floor = 1e-6 * mean;
  for (double& x : w) x = std::max(x, floor);
  return w;
}

std::vector<Eigen::Vector2d> mixed_harmonic_rectangle(const TriMesh& mesh, const EdgeTopology& topology,
                                                      const DiskSides& sides) {
  const std::vector<double> w = clamped_cotan_weights(mesh, topology);
  const auto [x, energy_x] = harmonic_coordinate(mesh, topology, w, sides, 3, 1);
  const auto [y, energy_y] = harmonic_coordinate(mesh, topology, w, sides, 0, 2);
  // For a W x H rectangle E_x = H / W and E_y = W / H.
  const double aspect = std::sqrt(energy_x / energy_y);  // H / W
  std::vector<Eigen::Vector2d> uv(mesh.num_vertices());
  for (int v = 0; v < mesh.num_vertices(); ++v) uv[v] = {x[v], aspect * y[v]};
  return uv;
}

std::vector<std::array<double, 3>> surface_face_lengths(const TriMesh& mesh) {
  std::vector<std::array<double, 3>> lengths(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) lengths[f] = face_lengths(mesh, f);
  return lengths;
}

std::vector<std::array<double, 3>> metric_face_lengths(const EdgeTopology& topology, const std::vector<double>& lengths) {
  std::vector<std::array<double, 3>> out(topology.face_edges.size());
  for (size_t f = 0; f < out.size(); ++f)
    for (int k = 0; k < 3; ++k) out[f][k] = lengths[topology.face_edges[f][k]];
  return out;
}

void solve_mean_value_interior(const TriMesh& mesh, const std::vector<std::array<double, 3>>& face_lengths,
                               const std::vector<char>& fixed, std::vector<Eigen::Vector2d>& uv,
                               const std::string& what) {
  const int n = mesh.num_vertices();
  std::vector<int> row(n, -1);
  int next = 0;
  for (int v = 0; v < n; ++v)
    if (!fixed[v]) row[v] = next++;
  if (next == 0) return;
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(12 * mesh.num_faces());
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(next, 2);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const auto& t = mesh.faces[f];
    const auto& l = face_lengths[f];
    const TriangleAngles a = triangle_angles(l);
    for (int k = 0; k < 3; ++k) {
      const int i = t[k];
      if (row[i] < 0) continue;
      // tan(theta/2) of the metric's angle, bounded for (invalid) flat triangles.
      const double half = std::min(std::tan(0.5 * a.angle[k]), 1e8);
      for (int step = 1; step <= 2; ++step) {
        const int j = t[(k + step) % 3];
        const double len = l[(k + 3 - step) % 3];  // edge i-j is opposite the third corner
        const double weight = half / std::max(len, 1e-300);
        triplets.emplace_back(row[i], row[i], weight);
        if (row[j] >= 0)
          triplets.emplace_back(row[i], row[j], -weight);
        else
          rhs.row(row[i]) += weight * uv[j].transpose();
      }
    }
  }
  Eigen::SparseMatrix<double> matrix(next, next);
  matrix.setFromTriplets(triplets.begin(), triplets.end());
  matrix.makeCompressed();
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
  lu.compute(matrix);
  if (lu.info() != Eigen::Success) throw SolverError("conformal", what + ": sparse LU failed");
  const Eigen::MatrixXd solution = lu.solve(rhs);
  for (int v = 0; v < n; ++v)
    if (row[v] >= 0) uv[v] = solution.row(row[v]).transpose();
}

namespace {

// solve_mean_value_interior with the surface triangles' own edge lengths.
void surface_mean_value_interior(const TriMesh& mesh, const std::vector<char>& fixed, std::vector<Eigen::Vector2d>& uv,
                                 const std::string& what) {
  solve_mean_value_interior(mesh, surface_face_lengths(mesh), fixed, uv, what);
}

}  // namespace

void floater_interior(const TriMesh& mesh, const EdgeTopology& topology, const DiskSides& sides,
                      std::vector<Eigen::Vector2d>& uv) {
  (void)topology;
  const int n = mesh.num_vertices();
  // Boundary: keep the free coordinate along each side unless it is out of order or squeezed;
  // then use the side's arc length between its two corners. Squeezed: a gap below
  // kSqueezedGap x the side's mean gap, as a harmonic map leaves along a narrow peninsula (the
  // gaps shrink exponentially along it, and at ~1e-15 the interior's mean-value solve lays
  // triangles flat: 4 of them on a grid with a 1 x 14 strip on one side).
  constexpr double kSqueezedGap = 1e-6;
  for (int k = 0; k < 4; ++k) {
    const auto& side = sides.sides[k];
    const int coordinate = k % 2 == 0 ? 0 : 1;
    const double sign = k < 2 ? 1.0 : -1.0;
    const double mean_gap = sign * (uv[side.back()][coordinate] - uv[side.front()][coordinate]) /
                            std::max<double>(1.0, static_cast<double>(side.size()) - 1);
    bool ordered = true;
    for (size_t i = 1; i < side.size(); ++i)
      ordered = ordered && sign * (uv[side[i]][coordinate] - uv[side[i - 1]][coordinate]) > kSqueezedGap * mean_gap;
    if (ordered) continue;
    const std::vector<double> arc = arc_lengths(mesh, side);
    const double from = uv[side.front()][coordinate], to = uv[side.back()][coordinate];
    for (size_t i = 1; i + 1 < side.size(); ++i)
      uv[side[i]][coordinate] = from + (to - from) * arc[i] / arc.back();
  }

  std::vector<char> fixed(n, 0);
  for (int v = 0; v < n; ++v) fixed[v] = sides.is_boundary(v) ? 1 : 0;
  surface_mean_value_interior(mesh, fixed, uv, "Floater fallback");
}

std::vector<Eigen::Vector2d> floater_rectangle(const TriMesh& mesh, const std::array<std::vector<int>, 4>& sides,
                                               const std::array<std::vector<double>, 4>& side_arcs,
                                               const std::vector<std::array<double, 3>>& face_lengths,
                                               double width, double height, const std::string& what) {
  const int n = mesh.num_vertices();
  const std::array<Eigen::Vector2d, 4> corner{Eigen::Vector2d(0, 0), Eigen::Vector2d(width, 0),
                                              Eigen::Vector2d(width, height), Eigen::Vector2d(0, height)};
  std::vector<Eigen::Vector2d> uv(n, Eigen::Vector2d(0.5 * width, 0.5 * height));
  std::vector<char> fixed(n, 0);
  for (int k = 0; k < 4; ++k) {
    const auto& side = sides[k];
    const std::vector<double>& arc = side_arcs[k];
    const Eigen::Vector2d from = corner[k], to = corner[(k + 1) % 4];
    for (size_t i = 0; i < side.size(); ++i) {
      // A side of zero length (coincident vertices) still needs its vertices in order.
      const double t = arc.back() > 0 ? arc[i] / arc.back() : static_cast<double>(i) / (side.size() - 1);
      uv[side[i]] = from + t * (to - from);
      fixed[side[i]] = 1;
    }
  }
  solve_mean_value_interior(mesh, face_lengths, fixed, uv, what);
  return uv;
}

std::vector<Eigen::Vector2d> arc_length_floater_rectangle(const TriMesh& mesh,
                                                          const std::array<std::vector<int>, 4>& sides,
                                                          double width, double height) {
  std::array<std::vector<double>, 4> arcs;
  for (int k = 0; k < 4; ++k) arcs[k] = arc_lengths(mesh, sides[k]);
  return floater_rectangle(mesh, sides, arcs, surface_face_lengths(mesh), width, height, "arc-length Floater map");
}

std::vector<Eigen::Vector2d> metric_floater_rectangle(const TriMesh& mesh, const EdgeTopology& topology,
                                                      const std::array<std::vector<int>, 4>& sides,
                                                      const std::vector<double>& lengths) {
  // The sides joined into the boundary loop (each side ends where the next begins), so each step
  // along a side is one of its edges.
  std::vector<int> loop;
  for (const auto& side : sides) loop.insert(loop.end(), side.begin(), side.end() - 1);
  const std::vector<int> edges = loop_edges(topology, loop, mesh.num_vertices());
  std::array<std::vector<double>, 4> arcs;
  size_t step = 0;  // loop position of the side's first vertex
  for (int k = 0; k < 4; ++k) {
    const auto& side = sides[k];
    arcs[k].assign(side.size(), 0.0);
    for (size_t i = 1; i < side.size(); ++i) {
      const int e = edges[(step + i - 1) % edges.size()];
      arcs[k][i] = arcs[k][i - 1] + (e >= 0 ? lengths[e] : 0.0);
    }
    step += side.size() - 1;
  }
  const double width = 0.5 * (arcs[0].back() + arcs[2].back()), height = 0.5 * (arcs[1].back() + arcs[3].back());
  return floater_rectangle(mesh, sides, arcs, metric_face_lengths(topology, lengths), width, height,
                           "mean-value map of the flat metric");
}

}  // namespace otquad::conformal_detail
