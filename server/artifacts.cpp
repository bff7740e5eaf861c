#include "server/artifacts.h"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "server/ids.h"

namespace otquad::server {
namespace fs = std::filesystem;
namespace {

[[noreturn]] void throw_errno(const std::string& what, const fs::path& path) {
  throw std::system_error(errno, std::generic_category(), what + " " + path.string());
}

void fsync_path(const fs::path& path, int flags) {
  int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0) throw_errno("open", path);
  int rc = ::fsync(fd);
  int saved = errno;
  ::close(fd);
  errno = saved;
  if (rc != 0) throw_errno("fsync", path);
}

}  // namespace

void fsync_directory(const fs::path& dir) { fsync_path(dir, O_RDONLY | O_DIRECTORY); }

void publish_file(const fs::path& written, const fs::path& final_path) {
  fsync_path(written, O_RDONLY);
  fs::rename(written, final_path);
  fsync_directory(final_path.parent_path());
}

void write_file_atomic(const fs::path& path, std::string_view content) {
  fs::path tmp = path;
  tmp += ".tmp-" + random_id128().substr(0, 8);
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw_errno("create", tmp);
  std::size_t done = 0;
  while (done < content.size()) {
    ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      int saved = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      errno = saved;
      throw_errno("write", tmp);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    throw_errno("fsync", tmp);
  }
  fs::rename(tmp, path);
  fsync_directory(path.parent_path());
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

ArtifactStore::ArtifactStore(fs::path data_dir)
    : root_(std::move(data_dir)), jobs_(root_ / "jobs"), tmp_(root_ / "tmp") {
  fs::create_directories(jobs_);
  fs::create_directories(tmp_);
}

fs::path ArtifactStore::job_dir(const std::string& id) const {
  if (!is_valid_job_id(id)) throw std::invalid_argument("not a job id");
  return jobs_ / id;
}

fs::path ArtifactStore::scratch_dir(const std::string& id) const {
  if (!is_valid_job_id(id)) throw std::invalid_argument("not a job id");
  fs::path dir = tmp_ / (id + "-" + random_id128().substr(0, 8));
  fs::create_directories(dir);
  return dir;
}

void ArtifactStore::create_job_dir(const std::string& id,
                                   const std::vector<std::pair<std::string, std::string_view>>& files) {
  fs::path final_dir = job_dir(id);
  fs::path scratch = scratch_dir(id);
  try {
    for (const auto& [name, content] : files) {
      fs::path path = scratch / name;
      int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
      if (fd < 0) throw_errno("create", path);
      std::size_t done = 0;
      while (done < content.size()) {
        ssize_t n = ::write(fd, content.data() + done, content.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
          int saved = errno;
          ::close(fd);
          errno = saved;
          throw_errno("write", path);
        }
        done += static_cast<std::size_t>(n);
      }
      if (::fsync(fd) != 0) {
        int saved = errno;
        ::close(fd);
        errno = saved;
        throw_errno("fsync", path);
      }
      ::close(fd);
    }
    fsync_directory(scratch);
    fs::rename(scratch, final_dir);
    fsync_directory(jobs_);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(scratch, ec);
    throw;
  }
}

void ArtifactStore::remove_job(const std::string& id) {
  std::error_code ec;
  fs::remove_all(job_dir(id), ec);
}

int ArtifactStore::sweep(const std::set<std::string>& known) {
  int removed = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(tmp_, ec)) {
    fs::remove_all(entry.path(), ec);
    ++removed;
  }
  for (const auto& entry : fs::directory_iterator(jobs_, ec)) {
    std::string name = entry.path().filename().string();
    if (!known.count(name)) {
      fs::remove_all(entry.path(), ec);
      ++removed;
    }
  }
  return removed;
}

bool ArtifactStore::usable() const {
  if (::access(jobs_.c_str(), W_OK) != 0 || ::access(tmp_.c_str(), W_OK) != 0) return false;
  struct statvfs st {};
  if (::statvfs(root_.c_str(), &st) != 0) return false;
  // Below 64 MiB free, new uploads and results would likely fail half-way.
  return static_cast<double>(st.f_bavail) * static_cast<double>(st.f_frsize) > 64.0 * 1024 * 1024;
}

}  // namespace otquad::server
