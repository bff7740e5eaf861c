#pragma once
// Job folders on disk: <data>/jobs/<id>/ holding the upload (mesh.<ext>, spec.json) and the
// results (result.<fmt>, report.json, trace.json). Every file appears atomically (temp file,
// fsync, rename, fsync of the folder), so a crash never leaves a half-written artifact under its
// final name. Paths are built only from validated job ids and fixed names, never client text.
#include <filesystem>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace otquad::server {

// Writes `content` to `path` atomically (same-folder temp file + fsync + rename + fsync folder).
void write_file_atomic(const std::filesystem::path& path, std::string_view content);
// Makes an already written file durable under `final_path` (fsync, rename, fsync folder).
void publish_file(const std::filesystem::path& written, const std::filesystem::path& final_path);
void fsync_directory(const std::filesystem::path& dir);
std::string read_file(const std::filesystem::path& path);

class ArtifactStore {
 public:
  explicit ArtifactStore(std::filesystem::path data_dir);  // creates jobs/ and tmp/

  // The folder of a job; throws std::invalid_argument for anything but a valid job id.
  std::filesystem::path job_dir(const std::string& id) const;
  // A scratch folder under tmp/ (same file system, so renames out of it are atomic).
  std::filesystem::path scratch_dir(const std::string& id) const;
  // Creates jobs/<id>/ with `files` (name, content) complete and durable, or nothing at all.
  void create_job_dir(const std::string& id,
                      const std::vector<std::pair<std::string, std::string_view>>& files);
  void remove_job(const std::string& id);
  // Removes everything under tmp/ and job folders whose id is not in `known`; returns how many.
  int sweep(const std::set<std::string>& known);
  // The data folder exists, is writable and has some free space.
  bool usable() const;

 private:
  std::filesystem::path root_, jobs_, tmp_;
};

}  // namespace otquad::server
