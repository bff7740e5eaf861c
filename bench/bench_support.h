#pragma once
// Small helpers shared by the benchmark programs: wall time, medians, peak memory, shared data.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

// The benches time what the otquad programs do: their mains start with
// app::configure_process_memory(argv), as cli/main.cpp does.
#include "app/process_memory.h"

namespace otquad::bench {

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Peak resident set size of this process so far, MiB (ru_maxrss is KiB on Linux).
inline double peak_rss_mib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

template <class F>
double seconds_of(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// $OTQUAD_SHARED_DATA/meshes, else ../shared/data/meshes beside the source tree; empty if absent.
inline std::filesystem::path shared_meshes_dir(const std::string& source_dir) {
  if (const char* env = std::getenv("OTQUAD_SHARED_DATA"); env && *env)
    if (std::filesystem::is_directory(std::filesystem::path(env) / "meshes")) return std::filesystem::path(env) / "meshes";
  const auto dir = std::filesystem::path(source_dir).parent_path() / "shared" / "data" / "meshes";
  return std::filesystem::is_directory(dir) ? dir : std::filesystem::path();
}

}  // namespace otquad::bench
