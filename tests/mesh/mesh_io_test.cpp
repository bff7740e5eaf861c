#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <zlib.h>

#include "core/common/errors.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"
#include "tests/support/procedural_meshes.h"

using namespace otquad;
namespace fs = std::filesystem;

namespace {

using OmMesh = OpenMesh::TriMesh_ArrayKernelT<>;

// A scratch folder removed at the end of each test.
struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("otquad_mesh_io_" + std::to_string(std::random_device{}()));
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

OmMesh to_openmesh(const TriMesh& mesh) {
  OmMesh om;
  std::vector<OmMesh::VertexHandle> vh;
  for (const auto& p : mesh.positions) vh.push_back(om.add_vertex(OmMesh::Point(p.x(), p.y(), p.z())));
  for (const auto& f : mesh.faces) om.add_face(vh[f[0]], vh[f[1]], vh[f[2]]);
  return om;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void gzip_file(const std::string& from, const std::string& to) {
  const std::string bytes = read_bytes(from);
  gzFile gz = gzopen(to.c_str(), "wb");
  REQUIRE(gz);
  REQUIRE(gzwrite(gz, bytes.data(), static_cast<unsigned>(bytes.size())) == static_cast<int>(bytes.size()));
  gzclose(gz);
}

// Faces as position triples (rounded to float precision, rotated to a canonical start that keeps
// the orientation), sorted: equal for two files holding the same oriented triangles whatever the
// vertex numbering.
using FaceKey = std::array<std::array<long, 3>, 3>;
std::vector<FaceKey> face_keys(const std::vector<Eigen::Vector3d>& positions, const std::vector<std::array<int, 3>>& faces) {
  std::vector<FaceKey> keys;
  for (const auto& f : faces) {
    FaceKey k;
    for (int i = 0; i < 3; ++i)
      for (int c = 0; c < 3; ++c) k[i][c] = std::lround(positions[f[i]][c] * 1e5);
    const auto smallest = std::min_element(k.begin(), k.end());
    std::rotate(k.begin(), smallest, k.end());
    keys.push_back(k);
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

std::vector<std::array<int, 3>> soup_triangles(const PolygonSoup& soup) {
  std::vector<std::array<int, 3>> out;
  for (int f = 0; f < soup.num_faces(); ++f) {
    REQUIRE(soup.face_size(f) == 3);
    const int* v = &soup.face_indices[soup.face_offsets[f]];
    out.push_back({v[0], v[1], v[2]});
  }
  return out;
}

void check_same_mesh(const PolygonSoup& soup, const TriMesh& mesh) {
  CHECK(soup.num_vertices() == mesh.num_vertices());
  CHECK(soup.num_faces() == mesh.num_faces());
  CHECK(face_keys(soup.positions, soup_triangles(soup)) == face_keys(mesh.positions, mesh.faces));
  CHECK(validate_mesh(soup).is_valid_disk());
}

std::string parse_error_of(const std::string& bytes, const std::string& name) {
  try {
    read_polygon_soup_from_memory(bytes, name);
  } catch (const InputError& e) {
    return e.code() + ": " + e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("read_polygon_soup: round trip through every format, binary and gzip") {
  // A non-planar grid so STL's merge-by-position and float storage both matter.
  const TriMesh mesh = otquad::testing::height_field_mesh(6, 4, 3.0, 2.0, [](double x, double y) { return 0.1 * x * y; });
  const OmMesh om = to_openmesh(mesh);
  TempDir dir;
  struct Case {
    const char* name;
    bool binary;
  };
  for (const Case c : {Case{"m.obj", false}, Case{"m.off", false}, Case{"m.ply", false},
                       Case{"m_bin.ply", true}, Case{"m.stl", false}, Case{"m_bin.stl", true}}) {
    CAPTURE(c.name);
    OpenMesh::IO::Options options;
    if (c.binary) options += OpenMesh::IO::Options::Binary;
    const std::string path = dir.file(c.name);
    REQUIRE(OpenMesh::IO::write_mesh(om, path, options));
    check_same_mesh(read_polygon_soup(path), mesh);
    check_same_mesh(read_polygon_soup_from_memory(read_bytes(path), c.name), mesh);
    gzip_file(path, path + ".gz");
    check_same_mesh(read_polygon_soup(path + ".gz"), mesh);
  }
  // Binary OFF cannot be read from memory through OpenMesh: refused with a clear message.
  OpenMesh::IO::Options binary = OpenMesh::IO::Options::Binary;
  REQUIRE(OpenMesh::IO::write_mesh(om, dir.file("b.off"), binary));
  CHECK(parse_error_of(read_bytes(dir.file("b.off")), "b.off").find("binary OFF") != std::string::npos);
}

TEST_CASE("read_polygon_soup: OBJ variants keep polygons and indices as written") {
  const std::string obj =
      "# comment\r\n"
      "mtllib x.mtl\n"
      "o thing\n"
      "v 0 0 0\n"
      "v 1 0 0 1.0\n"           // w ignored
      "v 1 1 0 0.5 0.5 0.5\n"   // colour ignored
      "v +0 1e0 -0\n"
      "vt 0 0\nvn 0 0 1\n"
      "g part\ns off\nusemtl m\n"
      "f 1/1/1 2/1/1 3/1/1\n"
      "f 1//1 3//1 4//1\n"
      "f -4 -3 -2 -1\n"          // relative indices, a quad
      "f 1 2 9\n"                // out of range: kept for validation
      "f 1 1 2\n";               // repeated vertex: kept
  const PolygonSoup soup = read_polygon_soup_from_memory(obj, "x.OBJ");
  REQUIRE(soup.num_vertices() == 4);
  REQUIRE(soup.num_faces() == 5);
  CHECK(soup.positions[3] == Eigen::Vector3d(0, 1, 0));
  CHECK(soup.face_size(2) == 4);
  CHECK(std::vector<int>(soup.face_indices.begin() + 6, soup.face_indices.begin() + 10) == std::vector<int>{0, 1, 2, 3});
  CHECK(soup.face_indices[12] == 8);
  CHECK(std::vector<int>(soup.face_indices.begin() + 13, soup.face_indices.end()) == std::vector<int>{0, 0, 1});
}

TEST_CASE("read_polygon_soup: face index out of range in OFF and PLY does not crash") {
  const std::string off = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
  for (const auto& [bytes, name] : {std::pair{off, "a.off"}, std::pair{ply, "a.ply"}}) {
    CAPTURE(name);
    try {
      const PolygonSoup soup = read_polygon_soup_from_memory(bytes, name);
      const ValidationReport report = validate_mesh(soup);
      CHECK(!report.is_valid_disk());
    } catch (const InputError& e) {
      CHECK(std::string(e.code()) == "parse-error");
    }
  }
}

TEST_CASE("read_polygon_soup: garbage, truncated and unknown inputs give InputError") {
  CHECK(parse_error_of("v 1 2 3\n", "a.xyz").starts_with("unsupported-format"));
  CHECK(!is_supported_mesh_file("a.mat"));
  CHECK(is_supported_mesh_file("A.Obj.GZ"));
  CHECK_THROWS_AS(read_polygon_soup("/nonexistent/x.obj"), InputError);

  std::mt19937 rng(7);
  std::string garbage(4000, '\0');
  for (char& c : garbage) c = static_cast<char>(rng());
  for (const char* name : {"g.obj", "g.off", "g.ply", "g.stl", "g.obj.gz"}) {
    CAPTURE(name);
    CHECK(parse_error_of(garbage, name).starts_with("parse-error"));
  }
  CHECK(parse_error_of("", "e.obj").starts_with("parse-error"));
  // A lying OFF header must not make the reader loop (or allocate) for billions of faces.
  CHECK(parse_error_of("OFF\n3 4000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "l.off").find("truncated") != std::string::npos);
  CHECK(parse_error_of("hello world\n", "t.obj").starts_with("parse-error"));
  const std::string truncated_obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nv 1.0";
  const std::string msg = parse_error_of(truncated_obj, "t.obj");
  CHECK(msg.starts_with("parse-error"));
  CHECK(msg.find("line 5") != std::string::npos);
  CHECK(msg.find("t.obj") != std::string::npos);
  CHECK(parse_error_of("v 0 0 0\nv 1 0 0\nf 1 2\n", "t.obj").find("line 3") != std::string::npos);
  CHECK(parse_error_of("v 0 0 0\nf 1 2 x\n", "t.obj").starts_with("parse-error"));

  // Binary formats cut short.
  const TriMesh mesh = otquad::testing::grid_mesh(5, 5, 1.0, 1.0);
  const OmMesh om = to_openmesh(mesh);
  TempDir dir;
  for (const auto& [name, is_binary] : {std::pair{"c.ply", true}, std::pair{"c.stl", true}, std::pair{"c.off", false},
                                        std::pair{"t.ply", false}}) {
    CAPTURE(name);
    OpenMesh::IO::Options options;
    if (is_binary) options += OpenMesh::IO::Options::Binary;
    REQUIRE(OpenMesh::IO::write_mesh(om, dir.file(name), options));
    const std::string bytes = read_bytes(dir.file(name));
    const std::string cut = bytes.substr(0, bytes.size() * 2 / 3);
    CHECK(parse_error_of(cut, name).starts_with("parse-error"));
  }
  // A gzip stream cut short.
  REQUIRE(OpenMesh::IO::write_mesh(om, dir.file("z.obj")));
  gzip_file(dir.file("z.obj"), dir.file("z.obj.gz"));
  const std::string gz = read_bytes(dir.file("z.obj.gz"));
  CHECK(parse_error_of(gz.substr(0, gz.size() / 2), "z.obj.gz").starts_with("parse-error"));
}

TEST_CASE("write_obj_with_uv: v, vt per vertex and f a/a lines that read back") {
  const TriMesh mesh = otquad::testing::disk_mesh(2);
  std::vector<Eigen::Vector2d> uv;
  for (const auto& p : mesh.positions) uv.emplace_back(0.5 * p.x() + 0.5, 0.5 * p.y() + 0.5);
  TempDir dir;
  write_obj_with_uv(dir.file("uv.obj"), mesh, uv);
  const std::string text = read_bytes(dir.file("uv.obj"));
  CHECK(std::count(text.begin(), text.end(), '\n') == 2 * mesh.num_vertices() + mesh.num_faces());
  CHECK(text.find("f 1/1 ") != std::string::npos);
  const PolygonSoup soup = read_polygon_soup(dir.file("uv.obj"));
  REQUIRE(soup.num_vertices() == mesh.num_vertices());
  for (int v = 0; v < mesh.num_vertices(); ++v) CHECK(soup.positions[v] == mesh.positions[v]);  // exact: shortest round trip
  CHECK(soup_triangles(soup) == mesh.faces);
  CHECK_THROWS_AS(write_obj_with_uv(dir.file("bad.obj"), mesh, {}), InputError);
}
