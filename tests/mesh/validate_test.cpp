#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "core/common/errors.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"
#include "tests/support/procedural_meshes.h"
#include "tests/support/test_data.h"

using namespace otquad;
using otquad::testing::disk_mesh;
using otquad::testing::grid_mesh;

namespace {

void add_face(PolygonSoup& soup, std::vector<int> face) {
  soup.face_indices.insert(soup.face_indices.end(), face.begin(), face.end());
  soup.face_offsets.push_back(static_cast<int>(soup.face_indices.size()));
}

const ValidationIssue* find_issue(const ValidationReport& report, const std::string& code) {
  for (const auto& issue : report.issues)
    if (issue.code == code) return &issue;
  return nullptr;
}

std::vector<std::string> codes(const ValidationReport& report) {
  std::vector<std::string> out;
  for (const auto& issue : report.issues) out.push_back(issue.code);
  return out;
}

bool has(const std::vector<int>& ids, int id) { return std::find(ids.begin(), ids.end(), id) != ids.end(); }

// Two triangles: the unit square split along its diagonal.
PolygonSoup two_triangles() {
  PolygonSoup soup;
  soup.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  add_face(soup, {0, 1, 2});
  add_face(soup, {0, 2, 3});
  return soup;
}

}  // namespace

TEST_CASE("validate_mesh: a disk is valid, with its counts") {
  const ValidationReport report = validate_mesh(to_polygon_soup(disk_mesh(4)));
  CHECK(report.is_valid_disk());
  CHECK(report.issues.empty());
  CHECK(report.num_vertices == 1 + 6 + 12 + 18 + 24);
  CHECK(report.referenced_vertices == report.num_vertices);
  CHECK(report.components == 1);
  CHECK(report.boundary_loops == 1);
  CHECK(report.euler_characteristic == 1);
  REQUIRE(report.genus);
  CHECK(*report.genus == 0);
}

TEST_CASE("validate_mesh: not-triangle and index-out-of-range name the face") {
  PolygonSoup soup = two_triangles();
  add_face(soup, {1, 2, 3, 0});  // a quad, face 2
  add_face(soup, {0, 1, 9});     // face 3
  add_face(soup, {0, -1, 2});    // face 4
  const ValidationReport report = validate_mesh(soup);
  CHECK(!report.is_valid_disk());
  const auto* quad = find_issue(report, "not-triangle");
  REQUIRE(quad);
  CHECK(quad->count == 1);
  CHECK(quad->faces == std::vector<int>{2});
  const auto* range = find_issue(report, "index-out-of-range");
  REQUIRE(range);
  CHECK(range->count == 2);
  CHECK(range->faces == std::vector<int>{3, 4});
}

TEST_CASE("validate_mesh: nan-coordinate names the vertex") {
  PolygonSoup soup = two_triangles();
  soup.positions[2].y() = std::nan("");
  soup.positions[3].z() = INFINITY;
  const ValidationReport report = validate_mesh(soup);
  const auto* issue = find_issue(report, "nan-coordinate");
  REQUIRE(issue);
  CHECK(issue->vertices == std::vector<int>{2, 3});
}

TEST_CASE("validate_mesh: degenerate-face for zero area and repeated vertices") {
  PolygonSoup soup = two_triangles();
  soup.positions.push_back({2, 0, 0});  // vertex 4 on the line through 0 and 1
  add_face(soup, {1, 4, 2});            // a proper triangle, face 2
  add_face(soup, {0, 1, 4});            // collinear: zero area, face 3
  add_face(soup, {2, 2, 3});            // repeated vertex, face 4
  const ValidationReport report = validate_mesh(soup);
  const auto* issue = find_issue(report, "degenerate-face");
  REQUIRE(issue);
  CHECK(issue->count == 2);
  CHECK(issue->faces == std::vector<int>{3, 4});
  // Tiny but non-zero area is not degenerate.
  PolygonSoup sliver = two_triangles();
  sliver.positions[3] = {0.5, 0.5 + 1e-12, 0};
  CHECK(!find_issue(validate_mesh(sliver), "degenerate-face"));
}

TEST_CASE("validate_mesh: duplicate-face (same vertex set, any order) and its non-manifold edges") {
  PolygonSoup soup = to_polygon_soup(grid_mesh(2, 2, 1, 1));
  add_face(soup, {soup.face_indices[4], soup.face_indices[3], soup.face_indices[5]});  // face 1 again, reversed
  const ValidationReport report = validate_mesh(soup);
  const auto* dup = find_issue(report, "duplicate-face");
  REQUIRE(dup);
  CHECK(dup->count == 1);
  CHECK(dup->faces == std::vector<int>{8});
  CHECK(find_issue(report, "non-manifold-edge"));  // face 1's interior edges now have 3 faces
}

TEST_CASE("validate_mesh: non-manifold-edge names the edge and its faces") {
  PolygonSoup soup = two_triangles();
  soup.positions.push_back({0.5, 0.5, 1});
  add_face(soup, {2, 0, 4});  // a fin on the diagonal 0-2: three faces
  const ValidationReport report = validate_mesh(soup);
  const auto* issue = find_issue(report, "non-manifold-edge");
  REQUIRE(issue);
  CHECK(issue->count == 1);
  CHECK(issue->vertices == std::vector<int>{0, 2});
  CHECK(issue->faces == std::vector<int>{0, 1, 2});
  CHECK(!report.genus);
}

TEST_CASE("validate_mesh: non-manifold-vertex for a bow-tie") {
  PolygonSoup soup;
  soup.positions = {{0, 0, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}, {-1, -1, 0}};
  add_face(soup, {0, 1, 2});
  add_face(soup, {0, 3, 4});  // touches the first only at vertex 0
  const ValidationReport report = validate_mesh(soup);
  const auto* issue = find_issue(report, "non-manifold-vertex");
  REQUIRE(issue);
  CHECK(issue->count == 1);
  CHECK(issue->vertices == std::vector<int>{0});
  // Joined through one vertex, it is still one component; its boundary is one figure-eight.
  CHECK(report.components == 1);
  CHECK(!find_issue(report, "non-manifold-edge"));
}

TEST_CASE("validate_mesh: orientation when a face is flipped") {
  PolygonSoup soup = to_polygon_soup(grid_mesh(3, 3, 1, 1));
  std::swap(soup.face_indices[3 * 7 + 1], soup.face_indices[3 * 7 + 2]);  // flip face 7
  const ValidationReport report = validate_mesh(soup);
  const auto* issue = find_issue(report, "orientation");
  REQUIRE(issue);
  CHECK(issue->count >= 1);
  CHECK(issue->count <= 3);
  CHECK(has(issue->faces, 7));
  CHECK(!report.genus);
}

TEST_CASE("validate_mesh: components with their sizes") {
  PolygonSoup soup = to_polygon_soup(grid_mesh(2, 1, 1, 1));  // 4 faces, vertices 0..5
  const int base = soup.num_vertices();
  for (const auto& p : {Eigen::Vector3d(5, 0, 0), Eigen::Vector3d(6, 0, 0), Eigen::Vector3d(5, 1, 0)}) soup.positions.push_back(p);
  add_face(soup, {base, base + 1, base + 2});  // face 4, alone
  const ValidationReport report = validate_mesh(soup);
  CHECK(report.components == 2);
  const auto* issue = find_issue(report, "components");
  REQUIRE(issue);
  CHECK(issue->count == 2);
  CHECK(issue->faces == std::vector<int>{4});
  CHECK(issue->message.find("4, 1") != std::string::npos);
  CHECK(report.boundary_loops == 2);
  REQUIRE(report.genus);
  CHECK(*report.genus == 0);
}

TEST_CASE("validate_mesh: boundary-loops for an annulus and for a closed surface") {
  // Annulus: the 3x3 grid without its centre square.
  TriMesh grid = grid_mesh(3, 3, 3, 3);
  PolygonSoup annulus;
  annulus.positions = grid.positions;
  for (int f = 0; f < grid.num_faces(); ++f)
    if (f / 2 != 4) add_face(annulus, {grid.faces[f][0], grid.faces[f][1], grid.faces[f][2]});
  const ValidationReport a = validate_mesh(annulus);
  CHECK(a.boundary_loops == 2);
  const auto* loops = find_issue(a, "boundary-loops");
  REQUIRE(loops);
  CHECK(loops->count == 2);
  CHECK(loops->message.find("12, 4") != std::string::npos);
  CHECK(a.euler_characteristic == 0);
  CHECK(find_issue(a, "euler-characteristic"));

  PolygonSoup tet;
  tet.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const auto& f : {std::vector<int>{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}}) add_face(tet, f);
  const ValidationReport closed = validate_mesh(tet);
  CHECK(closed.boundary_loops == 0);
  CHECK(find_issue(closed, "boundary-loops"));
  CHECK(closed.euler_characteristic == 2);
  REQUIRE(closed.genus);
  CHECK(*closed.genus == 0);
}

TEST_CASE("validate_mesh: euler-characteristic with one boundary loop (punctured torus)") {
  // A 4x4 torus grid (identify opposite sides) with one square removed: one loop, genus 1.
  const int n = 4;
  PolygonSoup soup;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double u = 2 * M_PI * i / n, v = 2 * M_PI * j / n;
      soup.positions.push_back({(2 + std::cos(v)) * std::cos(u), (2 + std::cos(v)) * std::sin(u), std::sin(v)});
    }
  auto id = [&](int i, int j) { return (j % n) * n + (i % n); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      if (i == 0 && j == 0) continue;
      add_face(soup, {id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      add_face(soup, {id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  const ValidationReport report = validate_mesh(soup);
  CHECK(codes(report) == std::vector<std::string>{"euler-characteristic"});
  CHECK(report.boundary_loops == 1);
  CHECK(report.euler_characteristic == -1);
  REQUIRE(report.genus);
  CHECK(*report.genus == 1);
  CHECK(report.issues[0].message.find("genus 1") != std::string::npos);
}

TEST_CASE("validate_mesh: unreferenced vertices are a warning; to_tri_mesh drops them") {
  PolygonSoup soup = two_triangles();
  soup.positions.insert(soup.positions.begin() + 1, Eigen::Vector3d(9, 9, 9));  // new vertex 1, unused
  for (int& v : soup.face_indices)
    if (v >= 1) ++v;
  const ValidationReport report = validate_mesh(soup);
  CHECK(report.is_valid_disk());
  const auto* issue = find_issue(report, "unreferenced-vertex");
  REQUIRE(issue);
  CHECK(issue->severity == Severity::warning);
  CHECK(issue->vertices == std::vector<int>{1});
  CHECK(report.referenced_vertices == 4);

  std::vector<int> input_vertex;
  const TriMesh mesh = to_tri_mesh(soup, &input_vertex);
  CHECK(mesh.num_vertices() == 4);
  CHECK(input_vertex == std::vector<int>{0, 2, 3, 4});
  CHECK(mesh.faces == std::vector<std::array<int, 3>>{{0, 1, 2}, {0, 2, 3}});
  for (int v = 0; v < 4; ++v) CHECK(mesh.positions[v] == soup.positions[input_vertex[v]]);

  PolygonSoup quad;
  quad.positions = soup.positions;
  add_face(quad, {0, 2, 3, 4});
  CHECK_THROWS_AS(to_tri_mesh(quad), InputError);
}

namespace {
std::map<std::string, std::vector<std::string>> read_expectations(const std::string& path) {
  std::map<std::string, std::vector<std::string>> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    const auto tab = line.find('\t');
    if (tab == std::string::npos) continue;
    std::vector<std::string> alternatives;
    std::stringstream codes(line.substr(tab + 1));
    std::string code;
    while (std::getline(codes, code, '|')) {
      while (!code.empty() && std::isspace(static_cast<unsigned char>(code.back()))) code.pop_back();
      alternatives.push_back(code);
    }
    out[line.substr(0, tab)] = alternatives;
  }
  return out;
}
}  // namespace

TEST_CASE("shared bad meshes are refused with their expected codes") {
  const auto data = otquad::testing::shared_data_or_skip("shared bad meshes");
  if (!data) return;
  const auto expect = read_expectations(*data + "/bad/EXPECT.tsv");
  REQUIRE(!expect.empty());
  for (const auto& [name, alternatives] : expect) {
    CAPTURE(name);
    const ValidationReport report = validate_mesh(read_polygon_soup(*data + "/bad/" + name));
    CHECK(!report.is_valid_disk());
    const auto found = codes(report);
    CHECK(std::any_of(alternatives.begin(), alternatives.end(),
                      [&](const std::string& c) { return std::find(found.begin(), found.end(), c) != found.end(); }));
  }
  // Every other readable mesh file there (same meshes in other formats) is refused as well.
  for (const auto& entry : std::filesystem::directory_iterator(*data + "/bad")) {
    const std::string path = entry.path().string();
    if (!is_supported_mesh_file(path) || expect.count(entry.path().filename().string())) continue;
    CAPTURE(path);
    std::optional<PolygonSoup> soup;
    try {
      soup = read_polygon_soup(path);
    } catch (const InputError& e) {
      CHECK(e.code() == "parse-error");  // igea's PLY stores triangle strips
    }
    if (soup) CHECK(!validate_mesh(*soup).is_valid_disk());
  }
}

TEST_CASE("shared disk meshes are accepted, in every format present") {
  const auto data = otquad::testing::shared_data_or_skip("shared disk meshes");
  if (!data) return;
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(*data + "/meshes")) {
    const std::string path = entry.path().string();
    // The 100k+ upsampled meshes belong to the benchmark; the test keeps to the originals.
    if (!is_supported_mesh_file(path) || path.find("_sub_") != std::string::npos) continue;
    CAPTURE(path);
    const ValidationReport report = validate_mesh(read_polygon_soup(path));
    CHECK(report.is_valid_disk());
    CHECK(report.components == 1);
    CHECK(report.boundary_loops == 1);
    CHECK(report.euler_characteristic == 1);
    ++checked;
  }
  CHECK(checked >= 10);
}
