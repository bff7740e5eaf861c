// Load and validation timings of mesh files (median of 5 runs) and the process's peak RSS, as a
// markdown table. Usage: bench_mesh_io [FILES...]; with no argument, the meshes of
// ../shared/data/meshes beside the source tree (or $OTQUAD_SHARED_DATA/meshes).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "bench/bench_support.h"
#include "core/common/errors.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"

namespace fs = std::filesystem;
using otquad::PolygonSoup;
namespace bench = otquad::bench;

namespace {

constexpr int kRuns = 5;

using bench::median;
using bench::peak_rss_mib;

template <class F>
double seconds(F&& f) {
  return bench::seconds_of(std::forward<F>(f));
}

std::vector<std::string> default_files() {
  const fs::path dir = bench::shared_meshes_dir(OTQUAD_SOURCE_DIR);
  if (dir.empty()) return {};
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (otquad::is_supported_mesh_file(e.path().string())) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

int main(int argc, char** argv) {
  otquad::app::configure_process_memory(argv);
  std::vector<std::string> files(argv + 1, argv + argc);
  if (files.empty()) files = default_files();
  if (files.empty()) {
    std::fprintf(stderr, "bench_mesh_io: no mesh files (pass paths or provide ../shared/data/meshes)\n");
    return 1;
  }
  std::printf("| mesh | vertices | faces | load (s) | validate (s) | valid | peak RSS so far (MiB) |\n");
  std::printf("|---|---:|---:|---:|---:|---|---:|\n");
  for (const std::string& path : files) {
    try {
      std::vector<double> load, check;
      PolygonSoup soup;
      otquad::ValidationReport report;
      for (int run = 0; run < kRuns; ++run) {
        load.push_back(seconds([&] { soup = otquad::read_polygon_soup(path); }));
        check.push_back(seconds([&] { report = otquad::validate_mesh(soup); }));
      }
      std::printf("| %s | %d | %d | %.3f | %.3f | %s | %.0f |\n", fs::path(path).filename().c_str(), soup.num_vertices(),
                  soup.num_faces(), median(load), median(check), report.is_valid_disk() ? "yes" : "no", peak_rss_mib());
      std::fflush(stdout);
    } catch (const otquad::InputError& e) {
      std::printf("| %s | - | - | - | - | %s | - |\n", fs::path(path).filename().c_str(), e.code().c_str());
    }
  }
  return 0;
}
