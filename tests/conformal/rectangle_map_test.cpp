#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>

#include "core/common/errors.h"
#include "core/conformal/cetm_newton.h"
#include "core/conformal/harmonic_fallback.h"
#include "core/conformal/rectangle_map.h"
#include "core/conformal/refine.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/parameterization_check.h"
#include "core/mesh/topology.h"
#include "core/mesh/validate.h"
#include "tests/support/procedural_meshes.h"
#include "tests/support/test_data.h"

using namespace otquad;

namespace {

// Mean quasi-conformal ratio expected of the CETM map on meshes with decent triangles. The
// vertex-scaling metric is only discretely conformal: where the log scale factor changes fast
// (protrusions: the lion's and cow's heads), triangles shear; lion_8k gives ~1.075.
constexpr double kDecentMeanQc = 1.1;

TriMesh read_obj(const std::string& path) { return to_tri_mesh(read_polygon_soup(path)); }

// The invariants every successful map must satisfy, checked exactly.
void check_rectangle(const RectangleMap& map) {
  const double w = map.width, h = map.height;
  REQUIRE(w > 0);
  REQUIRE(h > 0);
  CHECK(map.report.modulus == doctest::Approx(w / h));
  const std::array<Eigen::Vector2d, 4> corner_uv = {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0),
                                                    Eigen::Vector2d(w, h), Eigen::Vector2d(0, h)};
  for (int k = 0; k < 4; ++k) CHECK(map.uv[map.corners[k]] == corner_uv[k]);
  for (int k = 0; k < 4; ++k) {
    const auto& side = map.sides[k];
    REQUIRE(side.size() >= 2);
    CHECK(side.front() == map.corners[k]);
    CHECK(side.back() == map.corners[(k + 1) % 4]);
    bool on_side = true, ordered = true;
    for (size_t i = 0; i < side.size(); ++i) {
      const Eigen::Vector2d p = map.uv[side[i]];
      if (k == 0) on_side = on_side && p.y() == 0;
      if (k == 1) on_side = on_side && p.x() == w;
      if (k == 2) on_side = on_side && p.y() == h;
      if (k == 3) on_side = on_side && p.x() == 0;
      if (i == 0) continue;
      const Eigen::Vector2d q = map.uv[side[i - 1]];
      if (k == 0) ordered = ordered && p.x() > q.x();
      if (k == 1) ordered = ordered && p.y() > q.y();
      if (k == 2) ordered = ordered && p.x() < q.x();
      if (k == 3) ordered = ordered && p.y() < q.y();
    }
    CHECK_MESSAGE(on_side, "side " << k);
    CHECK_MESSAGE(ordered, "side " << k);
  }
  CHECK(non_positive_faces(map.mesh.faces, map.uv).empty());
  CHECK(map.report.inverted_triangles == 0);
  // The sides together are the whole boundary of the refined mesh.
  size_t side_vertices = 0;
  for (const auto& side : map.sides) side_vertices += side.size() - 1;
  CHECK(side_vertices == boundary_loop(map.mesh).size());
}

}  // namespace

TEST_CASE("map_to_rectangle: a flat rectangle grid maps to a similarity of itself") {
  const TriMesh grid = testing::grid_mesh(24, 12, 2.0, 1.0);
  const int nx = 24, ny = 12;
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  ConformalOptions options;
  options.corners = std::array<int, 4>{id(0, 0), id(nx, 0), id(nx, ny), id(0, ny)};
  const RectangleMap map = map_to_rectangle(grid, options);
  check_rectangle(map);
  CHECK(map.report.path == "cetm-newton");
  CHECK(map.report.max_angle_error < 1e-10);
  CHECK(map.report.modulus == doctest::Approx(2.0).epsilon(1e-9));
  CHECK(map.report.split_ears == 0);
  CHECK(map.report.split_chords == 0);
  const double s = map.width / 2.0;
  double worst = 0;
  for (int v = 0; v < grid.num_vertices(); ++v)
    worst = std::max(worst, (map.uv[v] - s * grid.positions[v].head<2>()).norm());
  CHECK(worst < 1e-9);
  CHECK(map.report.quasi_conformal.max == doctest::Approx(1.0).epsilon(1e-9));
  CHECK(map.report.log_scale_spread < 1e-9);
}

TEST_CASE("metric_floater_rectangle: a flat metric is reproduced, a broken one still maps bijectively") {
  const int nx = 16, ny = 8;
  const TriMesh grid = testing::grid_mesh(nx, ny, 2.0, 1.0);
  const EdgeTopology topology = build_edge_topology(grid);
  const auto sides = testing::grid_sides(nx, ny);
  std::vector<double> lengths = conformal_detail::scaled_lengths(grid, topology, 1.0);

  // Mean-value weights reproduce linear functions, so the grid's own flat metric gives the grid.
  const std::vector<Eigen::Vector2d> flat = conformal_detail::metric_floater_rectangle(grid, topology, sides, lengths);
  double worst = 0;
  for (int v = 0; v < grid.num_vertices(); ++v) worst = std::max(worst, (flat[v] - grid.positions[v].head<2>()).norm());
  CHECK(worst < 1e-9);

  // Interior edges three times too long break the triangle inequality of their triangles (as a
  // converged CETM metric can): there is no unfolding, but the map stays bijective with the sides
  // straight and spaced by the metric.
  int broken = 0;
  for (size_t e = 0; e < lengths.size(); e += 37) {
    if (topology.edge_faces[e][1] < 0) continue;  // boundary edges keep the sides' spacing
    lengths[e] *= 3.0;
    ++broken;
  }
  REQUIRE(broken > 3);
  const std::vector<Eigen::Vector2d> uv = conformal_detail::metric_floater_rectangle(grid, topology, sides, lengths);
  CHECK(non_positive_faces(grid.faces, uv).empty());
  for (int k = 0; k < 4; ++k)
    for (int v : sides[k]) {
      if (k % 2 == 0) CHECK(uv[v].y() == doctest::Approx(k == 0 ? 0.0 : 1.0));
      else CHECK(uv[v].x() == doctest::Approx(k == 1 ? 2.0 : 0.0));
    }
}

TEST_CASE("map_to_rectangle: automatic corners of a grid are its corners") {
  const TriMesh grid = testing::grid_mesh(16, 16, 1.0, 1.0);
  std::string method;
  const auto corners = choose_rectangle_corners(grid, &method);
  CHECK(method == "boundary-turns");
  std::vector<int> sorted(corners.begin(), corners.end());
  std::sort(sorted.begin(), sorted.end());
  CHECK(sorted == std::vector<int>{0, 16, 16 * 17, 16 * 17 + 16});
  const RectangleMap map = map_to_rectangle(grid);
  check_rectangle(map);
  CHECK(map.report.modulus == doctest::Approx(1.0).epsilon(1e-9));
}

TEST_CASE("map_to_rectangle: a flat disk maps with harmonic-measure corners and modulus near 1") {
  const TriMesh disk = testing::disk_mesh(12);
  const RectangleMap map = map_to_rectangle(disk);
  check_rectangle(map);
  CHECK(map.report.corner_method.starts_with("harmonic-measure"));
  CHECK(map.report.path == "cetm-newton");
  CHECK(map.report.max_angle_error < 1e-10);
  CHECK(map.report.modulus == doctest::Approx(1.0).epsilon(0.1));
  CHECK(map.report.quasi_conformal.mean < kDecentMeanQc);
}

TEST_CASE("boundary_corner_angle_deg: right, straight and reflex corners of flat shapes") {
  const TriMesh grid = testing::grid_mesh(8, 8, 1.0, 1.0);
  CHECK(boundary_corner_angle_deg(grid, 0, 0.3) == doctest::Approx(90));
  CHECK(boundary_corner_angle_deg(grid, 8, 0.3) == doctest::Approx(90));
  CHECK(boundary_corner_angle_deg(grid, 4, 0.3) == doctest::Approx(180));  // middle of side 0
  // Past the corner the chords bend: from vertex 7 (x = 0.875), 0.3 along the boundary is (1, 0.175).
  CHECK(boundary_corner_angle_deg(grid, 7, 0.3) == doctest::Approx(180 - std::atan2(0.175, 0.125) * 180 / std::numbers::pi));
  // An L: the grid without its upper right quarter; vertex (4, 4) is a reflex corner.
  TriMesh ell;
  ell.positions = grid.positions;
  for (const auto& t : grid.faces) {
    const Eigen::Vector3d centre = (grid.positions[t[0]] + grid.positions[t[1]] + grid.positions[t[2]]) / 3;
    if (!(centre.x() > 0.5 && centre.y() > 0.5)) ell.faces.push_back(t);
  }
  CHECK(boundary_corner_angle_deg(ell, 4 * 9 + 4, 0.25) == doctest::Approx(270));
  // Tilting the shape out of the plane does not change its angles.
  TriMesh tilted = grid;
  for (auto& p : tilted.positions) p = Eigen::Vector3d(p.x(), 0.6 * p.y(), 0.8 * p.y());
  CHECK(boundary_corner_angle_deg(tilted, 0, 0.3) == doctest::Approx(90));
  CHECK_THROWS_AS((void)boundary_corner_angle_deg(grid, 40, 0.3), InputError);  // interior vertex
}

TEST_CASE("choose_rectangle_corners: each corner moves to a nearby rounded tip") {
  // A disk with four smooth bumps at uneven angles: no rotation of equal quarters hits all four,
  // moving the corners independently does.
  TriMesh shape = testing::disk_mesh(16);
  const std::array<double, 4> tips = {10, 95, 190, 265};  // degrees
  for (auto& p : shape.positions) {
    const double theta = std::atan2(p.y(), p.x()) * 180 / std::numbers::pi;
    double f = 1;
    for (double tip : tips) {
      double d = std::abs(theta - tip);
      d = std::min(d, 360 - d);
      if (d < 15) f += 0.15 * std::pow(std::cos(d / 15 * std::numbers::pi / 2), 2);
    }
    p.x() *= f, p.y() *= f;
  }
  const RectangleMap map = map_to_rectangle(shape);
  check_rectangle(map);
  const auto& r = map.report;
  CAPTURE(r.corner_method);
  CHECK(r.corner_method.starts_with("harmonic-measure"));
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d p = shape.positions[map.corners[k]];
    const double theta = std::atan2(p.y(), p.x()) * 180 / std::numbers::pi;
    double nearest = 360;
    for (double tip : tips) nearest = std::min({nearest, std::abs(theta - tip), 360 - std::abs(theta - tip)});
    CHECK_MESSAGE(nearest < 6, "corner " << k << " at " << theta << " degrees");
    CHECK(r.corner_angles_deg[k] < 150);
    CHECK(r.corner_angles_deg[k] == doctest::Approx(boundary_corner_angle_deg(shape, map.corners[k], r.corner_scale)));
  }
  CHECK(r.modulus > 0.7);
  CHECK(r.modulus < 1.4);
}

TEST_CASE("map_to_rectangle: a curved height field") {
  const TriMesh surface = testing::height_field_mesh(30, 20, 3.0, 2.0, [](double x, double y) {
    return 0.4 * std::sin(2.0 * x) * std::cos(1.5 * y);
  });
  const RectangleMap map = map_to_rectangle(surface);
  check_rectangle(map);
  CHECK(map.report.path == "cetm-newton");
  CHECK(map.report.iterations > 0);
  CHECK(map.report.max_angle_error < 1e-10);
  CHECK(map.report.quasi_conformal.mean < 1.05);
  CHECK(map.report.log_area_ratio.std > 0);

  // The trace: one entry per iteration, errors ending below Newton's quadratic threshold, and the
  // factorisations counted (the first is made during the corner choice, so its step has none).
  const auto& trace = map.report.newton_trace;
  REQUIRE(static_cast<int>(trace.size()) == map.report.iterations);
  CHECK(trace.front().max_error > trace.back().max_error);
  CHECK(trace.back().step == 1.0);
  CHECK(!trace.front().refactorized);
  int refactorized = 0;
  for (const NewtonStep& step : trace) refactorized += step.refactorized;
  CHECK(map.report.factorizations == 1 + refactorized);
  CHECK(map.report.seconds_newton > 0);
  CHECK(map.report.seconds_corners + map.report.seconds_newton + map.report.seconds_layout <= map.report.seconds);
}

TEST_CASE("map_to_rectangle: the forced fallback is still bijective") {
  const TriMesh surface = testing::height_field_mesh(20, 20, 2.0, 2.0, [](double x, double y) {
    return 0.5 * std::exp(-4 * ((x - 1) * (x - 1) + (y - 1) * (y - 1)));
  });
  ConformalOptions options;
  options.force_fallback = true;
  const RectangleMap map = map_to_rectangle(surface, options);
  check_rectangle(map);
  CHECK((map.report.path == "harmonic" || map.report.path == "harmonic+floater"));
  CHECK(!map.report.fallback_reason.empty());
  // The harmonic pair of a square-symmetric surface has modulus 1.
  CHECK(map.report.modulus == doctest::Approx(1.0).epsilon(1e-6));
}

TEST_CASE("map_to_rectangle: ears and same-side chords are split") {
  // A 4 x 4 grid with a lone triangle glued below its edge (1,0)-(2,0): the new boundary vertex
  // has a single triangle.
  TriMesh grid = testing::grid_mesh(4, 4, 1.0, 1.0);
  auto id = [](int i, int j) { return j * 5 + i; };
  grid.positions.emplace_back(0.375, -0.1, 0.0);
  const int ear = grid.num_vertices() - 1;
  grid.faces.push_back({id(1, 0), ear, id(2, 0)});
  ConformalOptions options;
  options.corners = std::array<int, 4>{id(0, 0), id(4, 0), id(4, 4), id(0, 4)};
  const RectangleMap map = map_to_rectangle(grid, options);
  check_rectangle(map);
  CHECK(map.report.split_ears == 1);
  REQUIRE(map.added_vertex_parents.size() >= 1);
  CHECK(map.num_input_vertices == grid.num_vertices());
  const auto parents = map.added_vertex_parents[0];
  CHECK(((parents[0] == id(1, 0) && parents[1] == id(2, 0)) || (parents[0] == id(2, 0) && parents[1] == id(1, 0))));
  for (int v = 0; v < grid.num_vertices(); ++v) CHECK(map.mesh.positions[v] == grid.positions[v]);
  CHECK(map.report.split_chords == 0);  // the ear's edge is counted as an ear
  CHECK(map.report.path == "cetm-newton");
}

TEST_CASE("map_to_rectangle: an interior chord between two vertices of one side is split") {
  // A cap glued below the grid edge (1,0)-(2,0): boundary vertex x and interior vertex i. The old
  // boundary edge becomes an interior edge joining two vertices of side 0, while x keeps two
  // triangles (so it is a chord, not an ear).
  TriMesh grid = testing::grid_mesh(4, 4, 1.0, 1.0);
  auto id = [](int i, int j) { return j * 5 + i; };
  const double h = 0.25;
  grid.positions.emplace_back(1.5 * h, -0.5 * h, 0.0);
  grid.positions.emplace_back(1.5 * h, -0.2 * h, 0.0);
  const int x = grid.num_vertices() - 2, i = grid.num_vertices() - 1;
  grid.faces.push_back({id(2, 0), id(1, 0), i});
  grid.faces.push_back({id(1, 0), x, i});
  grid.faces.push_back({x, id(2, 0), i});
  ConformalOptions options;
  options.corners = std::array<int, 4>{id(0, 0), id(4, 0), id(4, 4), id(0, 4)};
  const RectangleMap map = map_to_rectangle(grid, options);
  check_rectangle(map);
  CHECK(map.report.split_ears == 0);
  CHECK(map.report.split_chords == 1);
  CHECK(map.report.path == "cetm-newton");
}

TEST_CASE("map_to_rectangle: bad corners are refused with invalid-corners") {
  const TriMesh grid = testing::grid_mesh(4, 4, 1.0, 1.0);
  auto refuses = [&](std::array<int, 4> corners, const std::string& needle) {
    ConformalOptions options;
    options.corners = corners;
    try {
      (void)map_to_rectangle(grid, options);
      FAIL("accepted corners");
    } catch (const InputError& e) {
      CHECK(e.code() == "invalid-corners");
      CHECK_MESSAGE(std::string(e.what()).find(needle) != std::string::npos, e.what());
    }
  };
  refuses({0, 4, 24, 12}, "12");       // 12 is interior (vertex (2,2))
  refuses({0, 4, 24, 4}, "twice");     // repeated
  refuses({0, 20, 24, 4}, "loop order");  // clockwise
  refuses({0, 4, 24, 99}, "does not exist");
}

TEST_CASE("map_to_rectangle: progress is reported and a stop request cancels") {
  const TriMesh surface = testing::height_field_mesh(10, 10, 1.0, 1.0, [](double x, double y) { return x * y; });
  int calls = 0;
  const RectangleMap map = map_to_rectangle(surface, {}, [&](const ProgressEvent& e) {
    CHECK(e.stage == "conformal");
    ++calls;
  });
  CHECK(calls == map.report.iterations + 1);
  std::stop_source source;
  source.request_stop();
  CHECK_THROWS_AS(map_to_rectangle(surface, {}, {}, source.get_token()), Cancelled);
}

TEST_CASE("map_to_rectangle: the bundled face with 5 ears") {
  const TriMesh face = read_obj(testing::bundled_data_dir() + "/human_face_5k.obj");
  REQUIRE(face.num_faces() == 10000);
  std::vector<int> faces_at(face.num_vertices(), 0);
  for (const auto& t : face.faces)
    for (int v : t) ++faces_at[v];
  const RectangleMap map = map_to_rectangle(face);
  int ears = 0, ears_at_corners = 0;
  for (int v : boundary_loop(face)) {
    ears += faces_at[v] == 1;
    ears_at_corners += faces_at[v] == 1 && std::count(map.corners.begin(), map.corners.end(), v) > 0;
  }
  CHECK(ears == 5);
  check_rectangle(map);
  CHECK(map.report.split_ears == ears - ears_at_corners);
  CHECK(map.report.path == "cetm-newton");
  CHECK(map.report.max_angle_error < 1e-10);
  CHECK(map.report.quasi_conformal.mean < kDecentMeanQc);
}

TEST_CASE("map_to_rectangle: every shared disk mesh") {
  const auto dir = testing::shared_data_or_skip("map_to_rectangle: every shared disk mesh");
  if (!dir) return;
  for (const std::string& path : testing::shared_disk_meshes(*dir, false)) {
    CAPTURE(path);
    const TriMesh mesh = read_obj(path);
    const RectangleMap map = map_to_rectangle(mesh);
    const auto& r = map.report;
    std::printf("%-28s V=%6d path=%-16s its=%2d err=%.1e M=%.3f qc(mean/p95/max)=%.4f/%.3f/%.2f "
                "logA std=%.2f spread=%.2f ears=%d chords=%d flat=%d angles=%.0f/%.0f/%.0f/%.0f corners=%s %.2fs %s\n",
                std::filesystem::path(path).filename().c_str(), mesh.num_vertices(), r.path.c_str(),
                r.iterations, r.max_angle_error, r.modulus, r.quasi_conformal.mean, r.quasi_conformal.p95,
                r.quasi_conformal.max, r.log_area_ratio.std, r.log_scale_spread, r.split_ears, r.split_chords, r.split_flat,
                r.corner_angles_deg[0], r.corner_angles_deg[1], r.corner_angles_deg[2], r.corner_angles_deg[3],
                r.corner_method.c_str(), r.seconds, r.fallback_reason.c_str());
    check_rectangle(map);
    for (int k = 0; k < 4; ++k) CHECK_MESSAGE(r.corner_angles_deg[k] < 180, "corner " << k);  // convex corners
    CHECK(r.modulus >= 0.5);
    CHECK(r.modulus <= 2.0);
    if (path.ends_with("alex_face_21k.obj")) {
      // Its boundary is smooth at the quad scale: the best corners found turn to ~162 degrees (the
      // harmonic-measure quarters alone gave 165-181).
      CHECK(*std::max_element(r.corner_angles_deg.begin(), r.corner_angles_deg.end()) < 165);
    }
    if (r.path == "cetm-newton") {
      CHECK(r.max_angle_error < 1e-10);
      CHECK(r.quasi_conformal.mean < kDecentMeanQc);
    }
  }
}

TEST_CASE("refreshed_topology: the same arrays as rebuilding the topology after splits") {
  using conformal_detail::EdgeSplit;
  auto same = [](const EdgeTopology& a, const EdgeTopology& b) {
    return a.edge_vertices == b.edge_vertices && a.face_edges == b.face_edges && a.edge_faces == b.edge_faces;
  };
  for (TriMesh mesh : {testing::grid_mesh(7, 5, 1.4, 1.0), testing::disk_mesh(6)}) {
    EdgeTopology topology = build_edge_topology(mesh);
    const int m0 = mesh.num_faces();
    for (int round = 0; round < 3; ++round) {
      // Interior and boundary edges, some sharing a face (split one after the other), one twice.
      std::vector<EdgeSplit> splits;
      for (int e = round; e < static_cast<int>(topology.edge_vertices.size()); e += 9)
        splits.push_back({topology.edge_vertices[e][0], topology.edge_vertices[e][1], 0.3});
      splits.push_back(splits.front());
      const std::vector<std::array<int, 3>> faces_before = mesh.faces;
      const auto parents = conformal_detail::split_edges(mesh, splits, nullptr);
      REQUIRE(parents.size() + 1 == splits.size());
      const EdgeTopology refreshed = conformal_detail::refreshed_topology(topology, faces_before, mesh);
      CHECK(same(refreshed, build_edge_topology(mesh)));
      topology = refreshed;
    }
    CHECK(mesh.num_faces() > m0);
    int boundary = 0;
    for (const auto& ef : topology.edge_faces) boundary += ef[1] < 0;
    CHECK(boundary > 0);
    CHECK(same(conformal_detail::refreshed_topology(topology, mesh.faces, mesh), topology));  // nothing changed
  }
}
