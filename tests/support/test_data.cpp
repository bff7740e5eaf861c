#include "tests/support/test_data.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace fs = std::filesystem;

namespace otquad::testing {

std::string bundled_data_dir() { return std::string(OTQUAD_SOURCE_DIR) + "/data"; }

std::optional<std::string> shared_data_dir() {
  if (const char* env = std::getenv("OTQUAD_SHARED_DATA"); env && *env) {
    if (fs::is_directory(env)) return std::string(env);
    return std::nullopt;
  }
  const fs::path candidate = fs::path(OTQUAD_SOURCE_DIR).parent_path() / "shared" / "data";
  if (fs::is_directory(candidate / "meshes")) return candidate.string();
  return std::nullopt;
}

std::optional<std::string> shared_data_or_skip(const char* test_name) {
  auto dir = shared_data_dir();
  if (!dir) std::printf("SKIP %s: ../shared/data is absent (set OTQUAD_SHARED_DATA to run it)\n", test_name);
  return dir;
}

std::vector<std::string> shared_disk_meshes(const std::string& data_dir, bool include_subdivided) {
  std::vector<std::string> out;
  for (const auto& entry : fs::directory_iterator(fs::path(data_dir) / "meshes")) {
    const std::string name = entry.path().filename().string();
    const bool obj = name.size() > 4 && name.ends_with(".obj");
    const bool objgz = name.ends_with(".obj.gz");
    if (!(obj || (objgz && include_subdivided))) continue;
    if (!include_subdivided && name.find("_sub_") != std::string::npos) continue;
    out.push_back(entry.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace otquad::testing
