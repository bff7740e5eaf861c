// Conformal map onto a rectangle, timed with the load (read + validate + to_tri_mesh), one run per
// mesh, printed as a markdown table with the path taken, iterations, errors and the process's peak
// RSS. Usage: bench_conformal [--disk] [--trace] [FILES...]; with no file the two speed targets of the issue
// (face_modelled_sub_103k.obj.gz, aphrodite_sub_221k.obj.gz) from ../shared/data/meshes. --disk
// times map_to_disk instead (Newton iterations, curvature rounds and the map's distortion).
// --trace adds, per mesh, the stage times and a table of the rectangle map's Newton iterations.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bench/bench_support.h"
#include "core/common/errors.h"
#include "core/conformal/disk_map.h"
#include "core/conformal/rectangle_map.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"

namespace fs = std::filesystem;

namespace {

using otquad::bench::peak_rss_mib;

double cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec + 1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

otquad::TriMesh load(const std::string& file) {
  const otquad::PolygonSoup soup = otquad::read_polygon_soup(file);
  const otquad::ValidationReport validation = otquad::validate_mesh(soup);
  if (!validation.is_valid_disk()) throw otquad::InputError("invalid-mesh", "not a valid disk");
  return otquad::to_tri_mesh(soup);
}

void bench_disk(const std::vector<std::string>& files) {
  std::printf("| mesh | V | map s | cpu s | path | Newton its | rounds | kappa change | qc p99 / max | log area std / max | spread u | peak RSS MiB |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& file : files) {
    try {
      const otquad::TriMesh mesh = load(file);
      const double cpu0 = cpu_seconds(), t0 = now();
      const otquad::DiskMap map = otquad::map_to_disk(mesh);
      const double t1 = now(), cpu = cpu_seconds() - cpu0;
      const auto& r = map.report;
      std::printf("| %s | %d | %.2f | %.2f | %s | %d | %d | %.1e | %.4f / %.3f | %.3f / %.3f | %.2f | %.0f |\n",
                  fs::path(file).filename().c_str(), mesh.num_vertices(), t1 - t0, cpu, r.path.c_str(), r.iterations,
                  r.curvature_rounds, r.curvature_change, r.quasi_conformal.p99, r.quasi_conformal.max,
                  r.log_area_ratio.std, std::max(-r.log_area_ratio.min, r.log_area_ratio.max), r.log_scale_spread,
                  peak_rss_mib());
      if (!r.fallback_reason.empty()) std::printf("|  | fallback: %s |\n", r.fallback_reason.c_str());
      std::fflush(stdout);
    } catch (const std::exception& e) {
      std::printf("| %s | error: %s |\n", fs::path(file).filename().c_str(), e.what());
    }
  }
}

void print_trace(const otquad::ConformalReport& r) {
  int pcg = 0;
  for (const otquad::NewtonStep& s : r.newton_trace) pcg += std::max(s.pcg_iterations, 0);
  std::printf("\n  corners %.2f s, Newton %.2f s, layout %.2f s, rest %.2f s; %d factorisations, %d PCG its\n\n",
              r.seconds_corners, r.seconds_newton, r.seconds_layout,
              r.seconds - r.seconds_corners - r.seconds_newton - r.seconds_layout, r.factorizations, pcg);
  std::printf("  | round | it | max angle err | flat / degenerate | step | capped | trials | PCG its | refactorised | s |\n");
  std::printf("  |---|---|---|---|---|---|---|---|---|---|\n");
  int it = 0, round = -1;
  for (const otquad::NewtonStep& s : r.newton_trace) {
    if (s.round != round) it = 0, round = s.round;
    std::printf("  | %d | %d | %.2e | %d / %d | %.3g | %s | %d | %d | %s | %.3f |\n", s.round, it++, s.max_error,
                s.flat_faces, s.degenerate_faces, s.step,
                s.capped ? "yes" : "", s.trials, s.pcg_iterations, s.refactorized ? "yes" : "", s.seconds);
  }
  std::printf("\n");
}

std::vector<std::string> default_files() {
  const fs::path dir = otquad::bench::shared_meshes_dir(OTQUAD_SOURCE_DIR);
  std::vector<std::string> files;
  if (dir.empty()) return files;
  for (const char* name : {"face_modelled_sub_103k.obj.gz", "aphrodite_sub_221k.obj.gz"})
    if (fs::exists(dir / name)) files.push_back((dir / name).string());
  return files;
}

}  // namespace

int main(int argc, char** argv) {
  otquad::app::configure_process_memory(argv);
  std::vector<std::string> files(argv + 1, argv + argc);
  const bool disk = !files.empty() && files.front() == "--disk";
  if (disk) files.erase(files.begin());
  const bool trace = !files.empty() && files.front() == "--trace";
  if (trace) files.erase(files.begin());
  if (files.empty()) files = default_files();
  if (files.empty()) {
    std::fprintf(stderr, "bench_conformal: no mesh given and ../shared/data/meshes is absent\n");
    return 1;
  }
  if (disk) {
    bench_disk(files);
    return 0;
  }
  std::printf("| mesh | V | load s | map s | total s | cpu s | path | corners | Newton its | factorisations | max angle err | modulus | qc mean / p95 | log area std | spread u | splits e/c/f | peak RSS MiB |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& file : files) {
    try {
      const double cpu0 = cpu_seconds(), t0 = now();
      const otquad::PolygonSoup soup = otquad::read_polygon_soup(file);
      const otquad::ValidationReport validation = otquad::validate_mesh(soup);
      if (!validation.is_valid_disk()) throw otquad::InputError("invalid-mesh", "not a valid disk");
      const otquad::TriMesh mesh = otquad::to_tri_mesh(soup);
      const double t1 = now();
      const otquad::RectangleMap map = otquad::map_to_rectangle(mesh);
      const double t2 = now(), cpu = cpu_seconds() - cpu0;
      const auto& r = map.report;
      std::printf("| %s | %d | %.2f | %.2f | %.2f | %.2f | %s | %s | %d | %d | %.1e | %.3f | %.4f / %.3f | %.2f | %.2f | %d/%d/%d | %.0f |\n",
                  fs::path(file).filename().c_str(), mesh.num_vertices(), t1 - t0, t2 - t1, t2 - t0, cpu,
                  r.path.c_str(), r.corner_method.c_str(), r.iterations, r.factorizations, r.max_angle_error, r.modulus,
                  r.quasi_conformal.mean, r.quasi_conformal.p95, r.log_area_ratio.std, r.log_scale_spread,
                  r.split_ears, r.split_chords, r.split_flat, peak_rss_mib());
      if (!r.fallback_reason.empty()) std::printf("|  | fallback: %s |\n", r.fallback_reason.c_str());
      if (trace) print_trace(r);
      std::fflush(stdout);
    } catch (const std::exception& e) {
      std::printf("| %s | error: %s |\n", fs::path(file).filename().c_str(), e.what());
    }
  }
  return 0;
}
