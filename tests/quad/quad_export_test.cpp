#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include <doctest/doctest.h>

#include "core/common/errors.h"
#include "core/quad/quad_mesh.h"
#include "tests/quad/quad_test_helpers.h"

using namespace otquad;
using namespace otquad::testing;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("otquad_quad_export_" + std::to_string(::getpid()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

struct Counts {
  long nodes = 0, quads = 0;
  bool ids_in_range = true;
};

std::vector<std::string> lines_of(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

void check_ids(Counts& c, std::istringstream& in, int count, long base) {
  for (int k = 0; k < count; ++k) {
    long id = -1;
    char comma = 0;
    in >> id;
    if (in.peek() == ',') in >> comma;
    if (id < base || id >= c.nodes + base) c.ids_in_range = false;
  }
}

Counts read_obj(const fs::path& file) {
  Counts c;
  auto lines = lines_of(file);
  for (const auto& l : lines)
    if (l.rfind("v ", 0) == 0) ++c.nodes;
  for (const auto& l : lines)
    if (l.rfind("f ", 0) == 0) {
      ++c.quads;
      std::istringstream in(l.substr(2));
      check_ids(c, in, 4, 1);
      std::string extra;
      if (in >> extra) c.ids_in_range = false;
    }
  return c;
}

Counts read_vtk(const fs::path& file) {
  Counts c;
  auto lines = lines_of(file);
  REQUIRE(lines.size() > 4);
  CHECK(lines[0].rfind("# vtk DataFile Version", 0) == 0);
  CHECK(lines[2] == "ASCII");
  CHECK(lines[3] == "DATASET UNSTRUCTURED_GRID");
  for (size_t k = 0; k < lines.size(); ++k) {
    std::istringstream head(lines[k]);
    std::string key;
    head >> key;
    if (key == "POINTS") head >> c.nodes;
    if (key == "CELLS") {
      long size = 0;
      head >> c.quads >> size;
      CHECK(size == 5 * c.quads);
      for (long q = 0; q < c.quads; ++q) {
        std::istringstream in(lines.at(k + 1 + q));
        int n = 0;
        in >> n;
        CHECK(n == 4);
        check_ids(c, in, 4, 0);
      }
    }
    if (key == "CELL_TYPES") {
      long n = 0;
      head >> n;
      CHECK(n == c.quads);
      for (long q = 0; q < n; ++q) CHECK(lines.at(k + 1 + q) == "9");
    }
  }
  return c;
}

Counts read_msh(const fs::path& file) {
  Counts c;
  auto lines = lines_of(file);
  REQUIRE(lines.size() > 8);
  CHECK(lines[0] == "$MeshFormat");
  CHECK(lines[1] == "2.2 0 8");
  for (size_t k = 0; k < lines.size(); ++k) {
    if (lines[k] == "$Nodes") {
      c.nodes = std::stol(lines.at(k + 1));
      CHECK(lines.at(k + 2 + c.nodes) == "$EndNodes");
    }
    if (lines[k] == "$Elements") {
      c.quads = std::stol(lines.at(k + 1));
      CHECK(lines.at(k + 2 + c.quads) == "$EndElements");
      for (long q = 0; q < c.quads; ++q) {
        std::istringstream in(lines.at(k + 2 + q));
        long id = 0;
        int type = 0, tags = 0, physical = 0, elementary = 0;
        in >> id >> type >> tags >> physical >> elementary;
        CHECK(id == q + 1);
        CHECK(type == 3);
        CHECK(tags == 2);
        CHECK(physical == 1);
        CHECK(elementary == 1);
        check_ids(c, in, 4, 1);
      }
    }
  }
  return c;
}

Counts read_inp(const fs::path& file) {
  Counts c;
  auto lines = lines_of(file);
  REQUIRE(!lines.empty());
  CHECK(lines[0] == "*HEADING");
  std::string block;
  for (const auto& l : lines) {
    if (l.empty() || l.rfind("**", 0) == 0) continue;
    if (l[0] == '*') {
      block = l;
      continue;
    }
    if (block == "*NODE") ++c.nodes;
    if (block.rfind("*ELEMENT", 0) == 0) {
      CHECK(block.find("TYPE=S4") != std::string::npos);
      ++c.quads;
      std::istringstream in(l);
      long id = 0;
      char comma = 0;
      in >> id >> comma;
      CHECK(id == c.quads);
      check_ids(c, in, 4, 1);
    }
  }
  return c;
}

}  // namespace

TEST_CASE("write_quad_mesh: every format re-reads to the right counts") {
  const GridCase c = make_grid_case(20, 12, 2.0, 1.0, true, true);
  const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, 14, 7);
  const TempDir dir;
  struct Format {
    const char* name;
    Counts (*read)(const fs::path&);
  };
  for (const Format& f : {Format{"mesh.obj", read_obj}, Format{"mesh.vtk", read_vtk},
                          Format{"mesh.msh", read_msh}, Format{"MESH.INP", read_inp}}) {
    CAPTURE(f.name);
    const fs::path file = dir.path / f.name;
    CHECK(is_supported_quad_output(file.string()));
    write_quad_mesh(file.string(), q);
    REQUIRE(fs::exists(file));
    CHECK(!fs::exists(file.string() + ".tmp"));
    const Counts counts = f.read(file);
    CHECK(counts.nodes == long(q.nodes.size()));
    CHECK(counts.quads == long(q.quads.size()));
    CHECK(counts.ids_in_range);
    // Writing again replaces the file whole.
    write_quad_mesh(file.string(), q);
    CHECK(f.read(file).quads == long(q.quads.size()));
  }
}

TEST_CASE("write_quad_mesh: positions round-trip exactly through OBJ") {
  const GridCase c = make_grid_case(10, 10, 1.0, 1.0, true, true);
  const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, 7, 7);
  const TempDir dir;
  const fs::path file = dir.path / "exact.obj";
  write_quad_mesh(file.string(), q);
  size_t n = 0;
  for (const auto& line : lines_of(file)) {
    if (line.rfind("v ", 0) != 0) continue;
    std::istringstream in(line.substr(2));
    double x, y, z;
    in >> x >> y >> z;
    REQUIRE(n < q.nodes.size());
    CHECK(x == q.nodes[n].x());
    CHECK(y == q.nodes[n].y());
    CHECK(z == q.nodes[n].z());
    ++n;
  }
  CHECK(n == q.nodes.size());
}

TEST_CASE("write_quad_mesh: unknown extensions and unwritable paths are input errors") {
  const GridCase c = make_grid_case(4, 4, 1.0, 1.0, false, false);
  const QuadMesh q = pull_back_grid(c.mesh, c.uv, c.domain, c.sides, 2, 2);
  const TempDir dir;
  for (const char* name : {"mesh.stl", "mesh", "dir.obj/mesh", "mesh.obj.gz"}) {
    CAPTURE(name);
    CHECK(!is_supported_quad_output((dir.path / name).string()));
    try {
      write_quad_mesh((dir.path / name).string(), q);
      FAIL("no error");
    } catch (const InputError& e) {
      CHECK(e.code() == "unsupported-format");
    }
    CHECK(!fs::exists(dir.path / name));
  }
  try {
    write_quad_mesh((dir.path / "missing" / "mesh.obj").string(), q);
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK(e.code() == "write-failed");
  }
}
