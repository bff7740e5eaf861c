// Keeps the dependency direction honest: core/ is mesh mathematics and must not include HTTP,
// JSON, logging, database or server headers.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

namespace fs = std::filesystem;

TEST_CASE("architecture: core includes no server-side library") {
  const std::regex forbidden(
      R"(#\s*include\s*[<"](httplib|nlohmann/|spdlog/|sqlite3|valijson/|server/|codec/|cli/)[^>"]*[>"])");
  const fs::path core = fs::path(OTQUAD_SOURCE_DIR) / "core";
  REQUIRE(fs::is_directory(core));
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(core)) {
    const auto ext = entry.path().extension();
    if (ext != ".h" && ext != ".cpp") continue;
    ++files;
    std::ifstream in(entry.path());
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      INFO(entry.path().string() << ":" << number << ": " << line);
      CHECK_FALSE(std::regex_search(line, forbidden));
    }
  }
  CHECK(files > 10);
}
