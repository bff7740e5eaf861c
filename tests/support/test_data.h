#pragma once
// Where the tests find data: the bundled sample in data/, and the optional ../shared folder.
#include <optional>
#include <string>
#include <vector>

namespace otquad::testing {

// The repository's data/ folder (bundled sample meshes).
std::string bundled_data_dir();

// ../shared/data beside the repository, or $OTQUAD_SHARED_DATA; empty when absent.
std::optional<std::string> shared_data_dir();

// Returns the shared data dir, or prints "SKIP <test>: ../shared/data is absent" and returns
// nothing; a test then returns early.
std::optional<std::string> shared_data_or_skip(const char* test_name);

// The disk meshes of shared/data/meshes (OBJ only, original sizes unless `include_subdivided`).
std::vector<std::string> shared_disk_meshes(const std::string& data_dir, bool include_subdivided);

}  // namespace otquad::testing
