#include "core/mesh/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>
#include <string_view>

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <zlib.h>

#include "core/common/errors.h"

namespace otquad {

namespace {

// Largest inflated size accepted from a .gz: a guard against decompression bombs (a 10M-vertex
// OBJ is about 600 MB).
constexpr std::size_t kMaxInflatedBytes = std::size_t{2} << 30;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

struct FormatName {
  std::string ext;  // "obj", "off", "ply", "stl"; empty when unsupported
  bool gzip = false;
};

FormatName format_of(const std::string& filename) {
  std::string name = lower(filename);
  FormatName f;
  if (name.ends_with(".gz")) {
    f.gzip = true;
    name.resize(name.size() - 3);
  }
  for (const char* ext : {"obj", "off", "ply", "stl"})
    if (name.ends_with(std::string(".") + ext)) f.ext = ext;
  return f;
}

[[noreturn]] void parse_error(const std::string& filename, const std::string& what) {
  throw InputError("parse-error", filename + ": " + what);
}

// A byte buffer that is not zero-filled first: on large meshes the first touch of fresh pages is
// a visible share of the load time, so each page should be touched once (by the data itself).
class ByteBuffer {
 public:
  ByteBuffer() = default;
  explicit ByteBuffer(std::size_t size) : data_(new char[size]), size_(size) {}
  char* data() { return data_.get(); }
  const char* data() const { return data_.get(); }
  std::size_t size() const { return size_; }
  void shrink(std::size_t size) { size_ = std::min(size, size_); }
  std::string_view view() const { return {data_.get(), size_}; }

 private:
  std::unique_ptr<char[]> data_;
  std::size_t size_ = 0;
};

ByteBuffer inflate_gzip(std::string_view bytes, const std::string& filename) {
  z_stream zs{};
  // 15 + 32: accept gzip or zlib headers (auto-detected).
  if (inflateInit2(&zs, 15 + 32) != Z_OK) parse_error(filename, "cannot initialise zlib");
  // A gzip trailer ends with the inflated size mod 2^32 (ISIZE): exact for one member under
  // 4 GiB, so one allocation suffices; the buffer still grows when the guess is short.
  std::size_t guess = bytes.size() * 4;
  if (bytes.size() >= 18) {
    std::uint32_t isize = 0;
    std::memcpy(&isize, bytes.data() + bytes.size() - 4, 4);
    // deflate never exceeds ~1032:1, which bounds a corrupt or hostile trailer.
    if (isize >= bytes.size() / 2) guess = std::min<std::size_t>(isize, bytes.size() * 1032 + 64);
  }
  ByteBuffer out(std::clamp<std::size_t>(guess, 1 << 16, kMaxInflatedBytes));
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  zs.avail_in = static_cast<uInt>(bytes.size());
  std::size_t produced = 0;
  auto fail = [&](const std::string& what) {
    inflateEnd(&zs);
    parse_error(filename, what);
  };
  while (true) {
    if (produced == out.size()) {
      if (out.size() >= kMaxInflatedBytes)
        fail("inflated data exceeds " + std::to_string(kMaxInflatedBytes >> 20) + " MiB");
      ByteBuffer bigger(std::min(out.size() * 2, kMaxInflatedBytes));
      std::memcpy(bigger.data(), out.data(), produced);
      out = std::move(bigger);
    }
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + produced);
    zs.avail_out = static_cast<uInt>(std::min<std::size_t>(out.size() - produced, 1u << 30));
    const int rc = inflate(&zs, Z_NO_FLUSH);
    produced = static_cast<std::size_t>(reinterpret_cast<char*>(zs.next_out) - out.data());
    if (rc == Z_STREAM_END) {
      if (zs.avail_in == 0) break;
      // Concatenated gzip members (as `cat a.gz b.gz` makes) are one stream.
      if (inflateReset(&zs) != Z_OK) fail("gzip: cannot continue after a member");
      continue;
    }
    if (rc == Z_BUF_ERROR && zs.avail_in == 0) fail("gzip data is truncated");
    if (rc != Z_OK && rc != Z_BUF_ERROR) fail(std::string("gzip: ") + (zs.msg ? zs.msg : "corrupt data"));
  }
  inflateEnd(&zs);
  out.shrink(produced);
  return out;
}

ByteBuffer read_file_bytes(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) throw InputError("parse-error", path + ": cannot open file");
  if (std::fseek(file.get(), 0, SEEK_END) != 0) throw InputError("parse-error", path + ": cannot read file");
  const long size = std::ftell(file.get());
  if (size < 0) throw InputError("parse-error", path + ": cannot read file");
  std::rewind(file.get());
  ByteBuffer bytes(static_cast<std::size_t>(size));
  if (size > 0 && std::fread(bytes.data(), 1, bytes.size(), file.get()) != bytes.size())
    throw InputError("parse-error", path + ": read failed");
  return bytes;
}

// ---------------------------------------------------------------------------------------------
// OBJ, by hand. Measured on aphrodite_sub_221k.obj (16.5 MB inflated, 222k v, 443k f; Release,
// this machine): OpenMesh's OBJ reader takes 1.15 s (it runs a std::stringstream per line and per
// face token, and reads two passes), far from the "well under a second" the service needs, and it
// also parses coordinates as float and silently drops repeated vertices inside a face, which
// validation must see. This single pass with std::from_chars reads the same file in ~0.1 s.

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

const char* skip_space(const char* p, const char* end) {
  while (p < end && is_space(*p)) ++p;
  return p;
}

PolygonSoup read_obj(std::string_view text, const std::string& filename) {
  PolygonSoup soup;
  {
    // Counting the statements first (a memchr pass, a few ms) lets every array be allocated
    // once: regrowth would copy and touch fresh pages twice.
    std::size_t vertices = 0, faces = 0;
    for (const char* p = text.data(); p && p < text.data() + text.size();) {
      if (p + 1 < text.data() + text.size() && is_space(p[1])) {
        vertices += p[0] == 'v';
        faces += p[0] == 'f';
      }
      p = static_cast<const char*>(std::memchr(p, '\n', text.data() + text.size() - p));
      if (p) ++p;
    }
    soup.positions.reserve(vertices);
    soup.face_offsets.reserve(faces + 1);
    soup.face_indices.reserve(faces * 3);
  }

  const char* p = text.data();
  const char* const end = p + text.size();
  long line = 0;
  auto fail = [&](const std::string& what) {
    parse_error(filename, "line " + std::to_string(line) + ": " + what);
  };
  while (p < end) {
    ++line;
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', end - p));
    if (!eol) eol = end;
    const char* q = skip_space(p, eol);
    p = eol + 1;
    if (q == eol || *q == '#') continue;

    const char* kw_end = q;
    while (kw_end < eol && !is_space(*kw_end)) ++kw_end;
    const std::string_view keyword(q, kw_end - q);
    q = kw_end;

    if (keyword == "v") {
      double xyz[3];
      for (double& c : xyz) {
        q = skip_space(q, eol);
        if (q < eol && *q == '+') ++q;  // from_chars does not take a leading '+'
        const auto r = std::from_chars(q, eol, c);
        if (r.ec == std::errc::result_out_of_range) {
          c = std::numeric_limits<double>::infinity();  // overflow: the nan-coordinate rule reports it
        } else if (r.ec != std::errc()) {
          fail("vertex needs three numbers");
        }
        q = r.ptr;
        if (q < eol && !is_space(*q)) fail("bad number in vertex");
      }
      soup.positions.emplace_back(xyz[0], xyz[1], xyz[2]);  // extra values (w, colours) ignored
    } else if (keyword == "f") {
      const int nv = soup.num_vertices();
      int corners = 0;
      while (true) {
        q = skip_space(q, eol);
        if (q == eol) break;
        long long index = 0;
        if (*q == '+') ++q;
        const auto r = std::from_chars(q, eol, index);
        if (r.ec != std::errc()) fail("bad vertex index in face");
        q = r.ptr;
        while (q < eol && !is_space(*q)) {  // texture/normal indices: checked for syntax only
          if (*q != '/' && *q != '-' && (*q < '0' || *q > '9')) fail("bad vertex index in face");
          ++q;
        }
        // 1-based; negative counts back from the latest vertex; 0 is invalid and becomes -1,
        // which validation reports as out of range.
        long long id = index > 0 ? index - 1 : (index < 0 ? nv + index : -1);
        if (id > std::numeric_limits<int>::max() || id < std::numeric_limits<int>::min()) id = -1;
        soup.face_indices.push_back(static_cast<int>(id));
        ++corners;
      }
      if (corners < 3) fail("face with " + std::to_string(corners) + " vertices (needs 3 or more)");
      soup.face_offsets.push_back(static_cast<int>(soup.face_indices.size()));
    } else {
      // Other statements (vt, vn, o, g, s, usemtl, mtllib, l, ...) carry nothing we use; a
      // keyword that is not a word means the file is not OBJ text.
      for (char c : keyword)
        if (!std::isalpha(static_cast<unsigned char>(c)) && c != '_')
          fail("unrecognised content (not an OBJ statement)");
    }
  }
  return soup;
}

// ---------------------------------------------------------------------------------------------
// Other formats through OpenMesh's readers, into an importer that keeps the file's own vertices
// and polygons. OpenMesh's mesh kernels refuse non-manifold faces; this importer accepts anything
// so validation sees the file as written.

class SoupImporter final : public OpenMesh::IO::BaseImporter {
 public:
  explicit SoupImporter(PolygonSoup& soup) : soup_(soup) {}

  OpenMesh::VertexHandle add_vertex(const OpenMesh::Vec3f& p) override {
    soup_.positions.emplace_back(p[0], p[1], p[2]);
    return OpenMesh::VertexHandle(soup_.num_vertices() - 1);
  }
  OpenMesh::VertexHandle add_vertex(const OpenMesh::Vec3d& p) override {
    soup_.positions.emplace_back(p[0], p[1], p[2]);
    return OpenMesh::VertexHandle(soup_.num_vertices() - 1);
  }
  OpenMesh::VertexHandle add_vertex() override { return add_vertex(OpenMesh::Vec3d(0, 0, 0)); }
  void set_point(OpenMesh::VertexHandle v, const OpenMesh::Vec3f& p) override {
    if (v.idx() >= 0 && v.idx() < soup_.num_vertices()) soup_.positions[v.idx()] = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  OpenMesh::FaceHandle add_face(const VHandles& ids) override {
    for (const auto& v : ids) soup_.face_indices.push_back(v.idx());
    soup_.face_offsets.push_back(static_cast<int>(soup_.face_indices.size()));
    return OpenMesh::FaceHandle(soup_.num_faces() - 1);
  }
  void reserve(unsigned int nv, unsigned int, unsigned int nf) override {
    // Header counts come from the file: cap them so a lying header cannot exhaust memory.
    soup_.positions.reserve(std::min(nv, 1u << 24));
    soup_.face_offsets.reserve(std::min(nf, 1u << 24) + 1);
  }
  size_t n_vertices() const override { return soup_.positions.size(); }
  size_t n_faces() const override { return static_cast<size_t>(soup_.num_faces()); }
  size_t n_edges() const override { return 0; }

  // Everything else a reader may hand over (normals, colours, texture data) is not needed.
  OpenMesh::HalfedgeHandle add_edge(OpenMesh::VertexHandle, OpenMesh::VertexHandle) override { return OpenMesh::HalfedgeHandle(); }
  OpenMesh::FaceHandle add_face(OpenMesh::HalfedgeHandle) override { return OpenMesh::FaceHandle(); }
  void add_face_texcoords(OpenMesh::FaceHandle, OpenMesh::VertexHandle, const std::vector<OpenMesh::Vec2f>&) override {}
  void add_face_texcoords(OpenMesh::FaceHandle, OpenMesh::VertexHandle, const std::vector<OpenMesh::Vec3f>&) override {}
  void set_face_texindex(OpenMesh::FaceHandle, int) override {}
  void set_halfedge(OpenMesh::VertexHandle, OpenMesh::HalfedgeHandle) override {}
  void set_normal(OpenMesh::VertexHandle, const OpenMesh::Vec3f&) override {}
  void set_normal(OpenMesh::VertexHandle, const OpenMesh::Vec3d&) override {}
  void set_color(OpenMesh::VertexHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(OpenMesh::VertexHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(OpenMesh::VertexHandle, const OpenMesh::Vec3f&) override {}
  void set_color(OpenMesh::VertexHandle, const OpenMesh::Vec4f&) override {}
  void set_texcoord(OpenMesh::VertexHandle, const OpenMesh::Vec2f&) override {}
  void set_status(OpenMesh::VertexHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_next(OpenMesh::HalfedgeHandle, OpenMesh::HalfedgeHandle) override {}
  void set_face(OpenMesh::HalfedgeHandle, OpenMesh::FaceHandle) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(OpenMesh::HalfedgeHandle, const OpenMesh::Vec2f&) override {}
  void set_texcoord(OpenMesh::VertexHandle, const OpenMesh::Vec3f&) override {}
  void set_texcoord(OpenMesh::HalfedgeHandle, const OpenMesh::Vec3f&) override {}
  void set_status(OpenMesh::HalfedgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec3f&) override {}
  void set_color(OpenMesh::EdgeHandle, const OpenMesh::Vec4f&) override {}
  void set_status(OpenMesh::EdgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_normal(OpenMesh::FaceHandle, const OpenMesh::Vec3f&) override {}
  void set_normal(OpenMesh::FaceHandle, const OpenMesh::Vec3d&) override {}
  void set_color(OpenMesh::FaceHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(OpenMesh::FaceHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(OpenMesh::FaceHandle, const OpenMesh::Vec3f&) override {}
  void set_color(OpenMesh::FaceHandle, const OpenMesh::Vec4f&) override {}
  void set_status(OpenMesh::FaceHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}

 private:
  PolygonSoup& soup_;
};

// OpenMesh's STL stream reader cannot tell ASCII from binary itself (its file reader looks at the
// file size): do the same check here. Returns true for binary.
bool stl_is_binary(std::string_view bytes, const std::string& filename) {
  if (bytes.size() >= 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);  // little endian on every platform we build for
    if (84 + 50 * static_cast<std::uint64_t>(count) == bytes.size()) return true;
    const std::size_t start = bytes.find_first_not_of(" \t\r\n");
    if (start == std::string::npos || lower(std::string(bytes.substr(start, 5))) != "solid")
      parse_error(filename, "binary STL header says " + std::to_string(count) + " triangles (" +
                                std::to_string(84 + 50 * std::uint64_t{count}) + " bytes) but the file has " +
                                std::to_string(bytes.size()) + " bytes (truncated or not STL)");
    return false;
  }
  const std::size_t start = bytes.find_first_not_of(" \t\r\n");
  if (start == std::string::npos || lower(std::string(bytes.substr(start, 5))) != "solid")
    parse_error(filename, "not an STL file (too short for binary, no 'solid' header)");
  return false;
}

// Element counts a header promises, so a short read can be told from a complete one.
struct DeclaredCounts {
  long long vertices = -1, faces = -1;
};

long long parse_count(std::string_view text) {
  long long n = -1;
  const char* p = skip_space(text.data(), text.data() + text.size());
  std::from_chars(p, text.data() + text.size(), n);
  return n;
}

// OFF: "OFF" line (any [ST][C][N] prefix), then "V F E". OpenMesh's stream reader would loop F
// times even past the end of the data (a lying header exhausts memory), so the counts are
// checked against the size first: an ASCII vertex needs >= 6 bytes, a face >= 8.
DeclaredCounts check_off_header(std::string_view bytes, const std::string& filename) {
  const std::size_t eol = bytes.find('\n');
  const std::string_view first = bytes.substr(0, eol);
  if (first.find("OFF") == std::string_view::npos) parse_error(filename, "missing OFF header line");
  // OpenMesh detects binary OFF only in its file-based probe (private for streams).
  if (first.find("BINARY") != std::string_view::npos)
    parse_error(filename, "binary OFF is not supported (use ASCII OFF, PLY or STL)");
  if (eol == std::string_view::npos) parse_error(filename, "OFF data ends after the header line");
  std::string_view rest = bytes.substr(eol + 1);
  while (!rest.empty() && (rest.front() == '#' || is_space(rest.front()) || rest.front() == '\n')) {
    if (rest.front() == '#') {
      const std::size_t e = rest.find('\n');
      rest = e == std::string_view::npos ? std::string_view() : rest.substr(e + 1);
    } else {
      rest.remove_prefix(1);
    }
  }
  DeclaredCounts counts;
  const char* p = rest.data();
  const char* end = p + rest.size();
  for (long long* n : {&counts.vertices, &counts.faces}) {
    p = skip_space(p, end);
    const auto r = std::from_chars(p, end, *n);
    if (r.ec != std::errc() || *n < 0) parse_error(filename, "bad vertex/face counts in the OFF header");
    p = r.ptr;
  }
  if (counts.vertices * 6 + counts.faces * 8 > static_cast<long long>(bytes.size()))
    parse_error(filename, "OFF header declares " + std::to_string(counts.vertices) + " vertices and " +
                              std::to_string(counts.faces) + " faces but the file has only " +
                              std::to_string(bytes.size()) + " bytes (truncated?)");
  return counts;
}

DeclaredCounts ply_header_counts(std::string_view bytes) {
  DeclaredCounts counts;
  const std::size_t end = bytes.find("end_header");
  const std::string_view header = bytes.substr(0, end);
  for (std::size_t at = header.find("element "); at != std::string_view::npos; at = header.find("element ", at + 8)) {
    const std::string_view rest = header.substr(at + 8);
    if (rest.starts_with("vertex ")) counts.vertices = parse_count(rest.substr(7));
    if (rest.starts_with("face ")) counts.faces = parse_count(rest.substr(5));
  }
  return counts;
}

PolygonSoup read_with_openmesh(std::string_view bytes, const std::string& ext, const std::string& filename) {
  DeclaredCounts declared;
  if (ext == "off") declared = check_off_header(bytes, filename);
  if (ext == "ply") declared = ply_header_counts(bytes);
  PolygonSoup soup;
  SoupImporter importer(soup);
  OpenMesh::IO::Options options;
  const bool binary = ext == "stl" && stl_is_binary(bytes, filename);
  if (binary) options += OpenMesh::IO::Options::Binary;
  std::istringstream in(std::string(bytes), std::ios::in | std::ios::binary);
  bool ok = false;
  std::string reader_messages;
  {
    // OpenMesh's readers are process-wide singletons that keep per-read state in members, so two
    // reads at once (server workers) would race: serialise them.
    static std::mutex openmesh_readers;
    const std::lock_guard lock(openmesh_readers);
    // OpenMesh reports problems on its own process-wide log streams (std::cerr/std::clog):
    // redirect them, once, into a capture buffer whose text goes into our error message, so
    // callers see one clear error and nothing else. Once, because OpenMesh's mostream never
    // frees a connected target on disconnect (connecting per read leaked under LeakSanitizer).
    static std::ostringstream captured;
    static const bool redirected = [] {
      ::omerr().disconnect(std::cerr);
      ::omlog().disconnect(std::clog);
      ::omerr().connect(captured);
      ::omlog().connect(captured);
      return true;
    }();
    (void)redirected;
    captured.str("");
    try {
      ok = OpenMesh::IO::IOManager().read(in, ext, importer, options);
    } catch (...) {
      ok = false;
    }
    ::omerr().flush();
    ::omlog().flush();
    reader_messages = captured.str();
  }
  if (!ok) {
    std::string detail = reader_messages;
    std::replace(detail.begin(), detail.end(), '\n', ' ');
    while (!detail.empty() && detail.back() == ' ') detail.pop_back();
    parse_error(filename, "the " + ext + " reader (OpenMesh) could not read the data (malformed or truncated)" +
                              (detail.empty() ? std::string() : ": " + detail.substr(0, 300)));
  }
  // The text readers keep going after a failed extraction (repeating the last values), so a
  // failed stream or a count short of the header's means malformed or truncated data.
  const bool text = ext == "off" || (ext == "ply" && bytes.find("format ascii") < bytes.find("end_header"));
  if (text && in.fail() && !in.eof()) parse_error(filename, "malformed " + ext + " data (a number could not be read)");
  if (text && in.fail() && soup.num_faces() > 0) parse_error(filename, ext + " data ends early (truncated)");
  if ((declared.vertices >= 0 && declared.vertices != soup.num_vertices()) ||
      (declared.faces >= 0 && declared.faces != soup.num_faces()))
    parse_error(filename, "header declares " + std::to_string(declared.vertices) + " vertices and " +
                              std::to_string(declared.faces) + " faces, data holds " +
                              std::to_string(soup.num_vertices()) + " and " + std::to_string(soup.num_faces()) +
                              " (truncated?)");
  return soup;
}

PolygonSoup read_soup(std::string_view bytes, const std::string& filename) {
  const FormatName format = format_of(filename);
  if (format.ext.empty())
    throw InputError("unsupported-format", filename + ": unsupported mesh format (use .obj, .off, .ply or .stl, optionally .gz)");
  ByteBuffer inflated;
  if (format.gzip) {
    inflated = inflate_gzip(bytes, filename);
    bytes = inflated.view();
  }
  if (bytes.empty()) parse_error(filename, "file is empty");
  PolygonSoup soup = format.ext == "obj" ? read_obj(bytes, filename) : read_with_openmesh(bytes, format.ext, filename);
  if (soup.num_faces() == 0) {
    const std::string_view header = bytes.substr(0, std::min<std::size_t>(bytes.size(), 4096));
    if (format.ext == "ply" && header.find("element tristrips") != std::string_view::npos)
      parse_error(filename, "PLY triangle strips (element tristrips) are not supported; convert to faces");
    parse_error(filename, "no faces found (" + std::to_string(soup.num_vertices()) + " vertices)");
  }
  return soup;
}

}  // namespace

bool is_supported_mesh_file(const std::string& filename) { return !format_of(filename).ext.empty(); }

PolygonSoup read_polygon_soup_from_memory(const std::string& bytes, const std::string& filename) {
  return read_soup(bytes, filename);
}

PolygonSoup read_polygon_soup(const std::string& path) {
  if (!is_supported_mesh_file(path))
    throw InputError("unsupported-format", path + ": unsupported mesh format (use .obj, .off, .ply or .stl, optionally .gz)");
  const ByteBuffer bytes = read_file_bytes(path);
  return read_soup(bytes.view(), path);
}

void write_obj_with_uv(const std::string& path, const TriMesh& mesh, const std::vector<Eigen::Vector2d>& uv) {
  if (uv.size() != mesh.positions.size())
    throw InputError("uv-size", "write_obj_with_uv: " + std::to_string(uv.size()) + " uv points for " +
                                    std::to_string(mesh.positions.size()) + " vertices");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "wb"), &std::fclose);
  if (!file) throw InputError("write-error", path + ": cannot open for writing");

  // Formatted into one buffer with std::to_chars (shortest round-trip form), written in chunks.
  std::string buf;
  buf.reserve(1 << 20);
  char num[32];
  auto put_double = [&](double x) {
    const auto r = std::to_chars(num, num + sizeof num, x);
    buf.append(num, r.ptr);
  };
  auto put_int = [&](int x) {
    const auto r = std::to_chars(num, num + sizeof num, x);
    buf.append(num, r.ptr);
  };
  auto flush = [&](bool force) {
    if (buf.size() < (1 << 20) && !force) return;
    if (std::fwrite(buf.data(), 1, buf.size(), file.get()) != buf.size())
      throw InputError("write-error", path + ": write failed");
    buf.clear();
  };
  for (const auto& p : mesh.positions) {
    buf += "v ";
    put_double(p.x());
    buf += ' ';
    put_double(p.y());
    buf += ' ';
    put_double(p.z());
    buf += '\n';
    flush(false);
  }
  for (const auto& t : uv) {
    buf += "vt ";
    put_double(t.x());
    buf += ' ';
    put_double(t.y());
    buf += '\n';
    flush(false);
  }
  for (const auto& f : mesh.faces) {
    buf += 'f';
    for (int v : f) {
      buf += ' ';
      put_int(v + 1);
      buf += '/';
      put_int(v + 1);
    }
    buf += '\n';
    flush(false);
  }
  flush(true);
  if (std::fflush(file.get()) != 0) throw InputError("write-error", path + ": write failed");
}

}  // namespace otquad
