// Quad-mesh exports for CAE users, chosen by the file extension. The whole file is built in
// memory with std::to_chars (shortest round-trip doubles: exact and compact, ~10x faster than
// iostream per number), then written to `path + ".tmp"`, flushed to disk and renamed over
// `path`, so a reader never sees a half-written file even if the process or machine dies.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>

#include <fcntl.h>
#include <unistd.h>

#include "core/common/errors.h"
#include "core/quad/quad_mesh.h"

namespace otquad {

namespace {

enum class Format { kObj, kVtk, kMsh, kInp, kUnknown };

Format format_of(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return Format::kUnknown;
  std::string ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == "obj") return Format::kObj;
  if (ext == "vtk") return Format::kVtk;
  if (ext == "msh") return Format::kMsh;
  if (ext == "inp") return Format::kInp;
  return Format::kUnknown;
}

// Appends numbers and text to one growing buffer.
class Writer {
 public:
  explicit Writer(size_t reserve) { text_.reserve(reserve); }
  Writer& operator<<(std::string_view s) {
    text_.append(s);
    return *this;
  }
  Writer& operator<<(char c) {
    text_.push_back(c);
    return *this;
  }
  Writer& operator<<(double v) {
    char buf[32];
    const auto res = std::to_chars(buf, buf + sizeof buf, v);
    text_.append(buf, res.ptr);
    return *this;
  }
  Writer& operator<<(long v) {
    char buf[24];
    const auto res = std::to_chars(buf, buf + sizeof buf, v);
    text_.append(buf, res.ptr);
    return *this;
  }
  Writer& operator<<(int v) { return *this << static_cast<long>(v); }
  Writer& operator<<(size_t v) { return *this << static_cast<long>(v); }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

// Worst-case text size (three 24-character doubles and an id per node, five ids per quad), so
// the buffer never reallocates and copies itself while growing.
size_t reserve_for(const QuadMesh& m) { return m.nodes.size() * 96 + m.quads.size() * 72 + 512; }

// The shortest round-trip form of a double can be "1e-05", which all four formats read.
void xyz(Writer& w, const Eigen::Vector3d& p, std::string_view sep) {
  w << p.x() << sep << p.y() << sep << p.z();
}

std::string obj_text(const QuadMesh& m) {
  Writer w(reserve_for(m));
  w << "# otquad quad mesh: " << m.nodes.size() << " nodes, " << m.quads.size() << " quads\n";
  for (const auto& p : m.nodes) {
    w << "v ";
    xyz(w, p, " ");
    w << '\n';
  }
  for (const auto& q : m.quads)
    w << "f " << q[0] + 1 << ' ' << q[1] + 1 << ' ' << q[2] + 1 << ' ' << q[3] + 1 << '\n';
  return w.text();
}

std::string vtk_text(const QuadMesh& m) {
  Writer w(reserve_for(m));
  w << "# vtk DataFile Version 3.0\notquad quad mesh\nASCII\nDATASET UNSTRUCTURED_GRID\n";
  w << "POINTS " << m.nodes.size() << " double\n";
  for (const auto& p : m.nodes) {
    xyz(w, p, " ");
    w << '\n';
  }
  w << "CELLS " << m.quads.size() << ' ' << 5 * m.quads.size() << '\n';
  for (const auto& q : m.quads) w << "4 " << q[0] << ' ' << q[1] << ' ' << q[2] << ' ' << q[3] << '\n';
  w << "CELL_TYPES " << m.quads.size() << '\n';
  for (size_t q = 0; q < m.quads.size(); ++q) w << "9\n";  // VTK_QUAD
  return w.text();
}

std::string msh_text(const QuadMesh& m) {
  Writer w(reserve_for(m));
  w << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n" << m.nodes.size() << '\n';
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    w << n + 1 << ' ';
    xyz(w, m.nodes[n], " ");
    w << '\n';
  }
  w << "$EndNodes\n$Elements\n" << m.quads.size() << '\n';
  // elm-number elm-type(3 = 4-node quadrangle) number-of-tags physical elementary node-ids
  for (size_t q = 0; q < m.quads.size(); ++q) {
    const auto& v = m.quads[q];
    w << q + 1 << " 3 2 1 1 " << v[0] + 1 << ' ' << v[1] + 1 << ' ' << v[2] + 1 << ' ' << v[3] + 1 << '\n';
  }
  w << "$EndElements\n";
  return w.text();
}

std::string inp_text(const QuadMesh& m) {
  Writer w(reserve_for(m));
  w << "*HEADING\notquad quad mesh: " << m.nodes.size() << " nodes, " << m.quads.size()
    << " S4 shell elements\n*NODE\n";
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    w << n + 1 << ", ";
    xyz(w, m.nodes[n], ", ");
    w << '\n';
  }
  w << "*ELEMENT, TYPE=S4, ELSET=QUADS\n";
  for (size_t q = 0; q < m.quads.size(); ++q) {
    const auto& v = m.quads[q];
    w << q + 1 << ", " << v[0] + 1 << ", " << v[1] + 1 << ", " << v[2] + 1 << ", " << v[3] + 1 << '\n';
  }
  return w.text();
}

[[noreturn]] void write_failed(const std::string& path, const char* what, int err) {
  throw InputError("write-failed", "write_quad_mesh: " + std::string(what) + " " + path + ": " +
                                       std::strerror(err));
}

void write_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) write_failed(tmp, "cannot create", errno);
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      write_failed(tmp, "cannot write", err);
    }
    done += static_cast<size_t>(n);
  }
  // Data on disk before the rename, or a power loss could leave an empty file under `path`.
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    write_failed(tmp, "cannot flush", err);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    write_failed(path, "cannot rename onto", err);
  }
}

}  // namespace

bool is_supported_quad_output(const std::string& path) { return format_of(path) != Format::kUnknown; }

void write_quad_mesh(const std::string& path, const QuadMesh& quads) {
  const Format format = format_of(path);
  if (format == Format::kUnknown)
    throw InputError("unsupported-format", "write_quad_mesh: " + path +
                                               ": unsupported extension (use .obj, .vtk, .msh or .inp)");
  const int num_nodes = static_cast<int>(quads.nodes.size());
  for (size_t q = 0; q < quads.quads.size(); ++q)
    for (int id : quads.quads[q])
      if (id < 0 || id >= num_nodes)
        throw InputError("bad-quad-index", "write_quad_mesh: quad " + std::to_string(q) +
                                               " refers to node " + std::to_string(id) + " of " +
                                               std::to_string(num_nodes));
  std::string text;
  switch (format) {
    case Format::kObj: text = obj_text(quads); break;
    case Format::kVtk: text = vtk_text(quads); break;
    case Format::kMsh: text = msh_text(quads); break;
    default: text = inp_text(quads); break;
  }
  write_atomically(path, text);
}

}  // namespace otquad
