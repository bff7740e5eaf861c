// Black-box runs of the real otquad binary: what a batch job sees (exit codes 0 done, 1 bad
// input, 2 solver failure; messages that name the problem; files and reports written).
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/server/schema_check.h"
#include "tests/support/procedural_meshes.h"
#include "tests/support/test_data.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Outcome {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

// Runs `otquad ARGS` through the shell (arguments are ours, quoted where they hold paths).
Outcome run_otquad(const std::string& args) {
  const std::string command = std::string("'") + OTQUAD_CLI_BIN + "' " + args + " 2>&1";
  Outcome out;
  FILE* pipe = popen(command.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) out.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  out.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

// Appended piecewise: "'" + s + "'" trips GCC 12's false -Wrestrict (GCC bug 105651).
std::string quoted(const fs::path& p) {
  std::string q(1, '\'');
  q.append(p.string());
  q.push_back('\'');
  return q;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// A scratch folder per test case, removed afterwards.
struct Scratch {
  fs::path dir;
  explicit Scratch(const char* name)
      : dir(fs::temp_directory_path() / ("otquad_cli_test_" + std::to_string(getpid()) + "_" + name)) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Scratch() { fs::remove_all(dir); }
};

const fs::path kSample = fs::path(otquad::testing::bundled_data_dir()) / "human_face_5k.obj";
const fs::path kSampleSpec = fs::path(otquad::testing::bundled_data_dir()) / "sample_spec.json";

long count_lines_starting(const std::string& text, const std::string& prefix) {
  long count = 0;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) count += line.rfind(prefix, 0) == 0;
  return count;
}

}  // namespace

TEST_CASE("cli: run on the bundled sample writes the quad mesh and a report that passes its schema") {
  Scratch s("run");
  const Outcome r = run_otquad("run " + quoted(kSample) + " --spec " + quoted(kSampleSpec) + " -o " +
                           quoted(s.dir / "quads.obj") + " --report " + quoted(s.dir / "report.json") + " --quiet");
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  const json report = json::parse(read_text(s.dir / "report.json"));
  const auto errors = otquad::testing::schema_errors("report", report);
  CHECK_MESSAGE(errors.empty(), (errors.empty() ? "" : errors.front()));
  CHECK(count_lines_starting(read_text(s.dir / "quads.obj"), "f ") == report["quads"]["count"].get<long>());
  CHECK(r.output.find("rectangle layout") != std::string::npos);
  // Every warning of the report is on stderr, and nothing else is called one.
  CHECK(count_lines_starting(r.output, "otquad run: warning: ") == static_cast<long>(report["warnings"].size()));
}

TEST_CASE("cli: a mesh that fails whole is meshed without its parts narrower than a quad, and says so") {
  // The square with a peninsula 2 squares wide and 60 long (ragged_boundary_test.cpp): the whole
  // mesh fails, the peninsula is narrower than a quad at 40 quads.
  Scratch s("narrow");
  const otquad::PolygonSoup soup = otquad::testing::grid_with_peninsula(12, 2, 60);
  std::ostringstream obj;
  for (const auto& p : soup.positions) obj << "v " << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  for (int f = 0; f < soup.num_faces(); ++f) {
    obj << 'f';
    for (int i = soup.face_offsets[f]; i < soup.face_offsets[f + 1]; ++i) obj << ' ' << soup.face_indices[i] + 1;
    obj << '\n';
  }
  write_text(s.dir / "peninsula.obj", obj.str());
  write_text(s.dir / "spec.json", R"({"quads": {"target_count": 40}})");
  const Outcome r = run_otquad("run " + quoted(s.dir / "peninsula.obj") + " --spec " + quoted(s.dir / "spec.json") +
                               " -o " + quoted(s.dir / "quads.obj") + " --report " + quoted(s.dir / "report.json"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  const json report = json::parse(read_text(s.dir / "report.json"));
  const auto errors = otquad::testing::schema_errors("report", report);
  CHECK_MESSAGE(errors.empty(), (errors.empty() ? "" : errors.front()));
  REQUIRE(report.contains("narrow_trim"));
  CHECK(report["narrow_trim"]["faces"].get<int>() > 200);
  CHECK(report["narrow_trim"]["failure"].get<std::string>().find("failed") != std::string::npos);
  CHECK(r.output.find("otquad run: warning: the whole mesh could not be meshed, so its parts narrower than") !=
        std::string::npos);
}

TEST_CASE("cli: --strict passes a mesh without folded quads") {
  Scratch s("strict");
  const Outcome r = run_otquad("run " + quoted(kSample) + " --spec " + quoted(kSampleSpec) + " -o " +
                           quoted(s.dir / "quads.vtk") + " --strict --quiet");
  CHECK_MESSAGE(r.exit_code == 0, r.output);
  CHECK(read_text(s.dir / "quads.vtk").rfind("# vtk DataFile", 0) == 0);
}

TEST_CASE("cli: a closed surface is bad input: exit 1 naming the rule") {
  Scratch s("closed");
  write_text(s.dir / "tetra.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n");
  const Outcome r = run_otquad("run " + quoted(s.dir / "tetra.obj") + " -o " + quoted(s.dir / "q.obj") + " --quiet");
  CHECK(r.exit_code == 1);
  CHECK_MESSAGE(r.output.find("boundary-loops") != std::string::npos, r.output);
  CHECK_FALSE(fs::exists(s.dir / "q.obj"));
}

TEST_CASE("cli: a bad spec is bad input: exit 1 naming the JSON pointer") {
  Scratch s("spec");
  write_text(s.dir / "spec.json", R"({"density": {"bumps": [{"vertex": 2056, "sigma": -3, "amplitude": 1}]}})");
  const Outcome r = run_otquad("run " + quoted(kSample) + " --spec " + quoted(s.dir / "spec.json") + " -o " +
                           quoted(s.dir / "q.obj") + " --quiet");
  CHECK(r.exit_code == 1);
  CHECK_MESSAGE(r.output.find("/density/bumps/0/sigma") != std::string::npos, r.output);
}

TEST_CASE("cli: usage errors exit 1 and point at --help") {
  Scratch s("usage");
  Outcome r = run_otquad("run " + quoted(kSample) + " -o " + quoted(s.dir / "q.stl"));
  CHECK(r.exit_code == 1);
  CHECK_MESSAGE(r.output.find(".obj, .vtk, .msh or .inp") != std::string::npos, r.output);
  r = run_otquad("run " + quoted(kSample) + " -o " + quoted(s.dir / "q.obj") + " --no-such-option");
  CHECK(r.exit_code == 1);
  CHECK_MESSAGE(r.output.find("--help") != std::string::npos, r.output);
  r = run_otquad("frobnicate");
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("unknown command") != std::string::npos);
}

TEST_CASE("cli: ot --dump writes the bare problem and ot-solve solves it") {
  Scratch s("ot");
  Outcome r = run_otquad("ot --dump " + quoted(s.dir / "problem.txt") + " " + quoted(kSample) + " --spec " +
                     quoted(kSampleSpec));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  std::istringstream problem(read_text(s.dir / "problem.txt"));
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  problem >> x0 >> y0 >> x1 >> y1;
  CHECK(x1 > x0);
  CHECK(y1 > y0);
  long points = 0;
  for (double x, y, mass; problem >> x >> y >> mass;) {
    CHECK_MESSAGE(mass > 0, "point " << points);
    ++points;
  }
  CHECK(points >= 5101);  // every vertex of the sample (refinement may add some)

  r = run_otquad("ot-solve " + quoted(s.dir / "problem.txt") + " --trace " + quoted(s.dir / "trace.json"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  const json trace = json::parse(read_text(s.dir / "trace.json"));
  REQUIRE(trace.is_object());
  CHECK_MESSAGE(trace.dump().find("max_rel_error") != std::string::npos, trace.dump().substr(0, 300));
}

TEST_CASE("cli: an OT that cannot reach its tolerance is a solver failure: exit 2 saying what and where") {
  Scratch s("solver");
  write_text(s.dir / "spec.json", R"({"solver": {"tolerance": 1e-9, "max_iterations": 1}})");
  const Outcome r = run_otquad("run " + quoted(kSample) + " --spec " + quoted(s.dir / "spec.json") + " -o " +
                               quoted(s.dir / "q.obj") + " --quiet");
  CHECK(r.exit_code == 2);
  CHECK_MESSAGE(r.output.find("ot stage failed") != std::string::npos, r.output);
  CHECK_MESSAGE(r.output.find("solver.max_iterations") != std::string::npos, r.output);
  CHECK_FALSE(fs::exists(s.dir / "q.obj"));
}
