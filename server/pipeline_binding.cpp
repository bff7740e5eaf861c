#include "server/pipeline_binding.h"

#include <algorithm>
#include <malloc.h>

#include "codec/report_json.h"
#include "codec/spec_json.h"
#include "codec/validation_json.h"
#include "core/common/errors.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"
#include "core/pipeline/pipeline.h"
#include "core/quad/quad_mesh.h"
#include "server/artifacts.h"

namespace otquad::server {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json errors_json(const codec::SpecErrors& errors) {
  json out = json::array();
  for (const auto& e : errors) out.push_back({{"pointer", e.pointer}, {"message", e.message}});
  return out;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The stored file name for an upload, from a fixed list (the client's name only selects it).
std::optional<std::string> stored_mesh_name(const std::string& filename) {
  std::string lower = filename;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  bool gz = ends_with(lower, ".gz");
  if (gz) lower.resize(lower.size() - 3);
  for (const char* ext : {".obj", ".off", ".ply", ".stl"})
    if (ends_with(lower, ext)) return std::string("mesh") + ext + (gz ? ".gz" : "");
  return std::nullopt;
}

}  // namespace

Admission check_upload_with_core(const std::string& mesh_bytes, const std::string& filename,
                                 const std::string& spec_text, const AdmissionLimits& limits) {
  Admission a;
  auto stored = stored_mesh_name(filename);
  if (!stored || !is_supported_mesh_file(*stored)) {
    a.error = ErrorCode::unsupported_mesh_format;
    a.detail = "the mesh file name must end in .obj, .off, .ply or .stl (optionally .gz)";
    return a;
  }
  a.stored_name = *stored;
  if (ends_with(*stored, ".gz")) {
    // gzip's trailer holds the inflated size mod 2^32: refuse obvious inflation bombs before
    // the reader inflates anything.
    if (mesh_bytes.size() < 18) {
      a.error = ErrorCode::invalid_mesh;
      a.detail = "the gzip file is truncated";
      a.extra = {{"errors", json::array({{{"pointer", "/mesh"}, {"code", "parse-error"}, {"message", a.detail}}})}};
      return a;
    }
    const auto* t = reinterpret_cast<const unsigned char*>(mesh_bytes.data() + mesh_bytes.size() - 4);
    std::uint64_t inflated = t[0] | (t[1] << 8) | (t[2] << 16) | (std::uint64_t(t[3]) << 24);
    if (inflated > 1024ull * 1024 * 1024) {
      a.error = ErrorCode::payload_too_large;
      a.detail = "the gzip file inflates to more than 1 GiB";
      return a;
    }
  }

  json doc = json::parse(spec_text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) {
    a.error = ErrorCode::malformed_request;
    a.detail = "the `spec` part is not valid JSON";
    return a;
  }
  codec::SpecParse parsed = codec::parse_spec(doc);
  if (!parsed.spec) {
    a.error = ErrorCode::invalid_spec;
    a.detail = "the density spec breaks " + std::to_string(parsed.errors.size()) + " rule(s)";
    a.extra = {{"errors", errors_json(parsed.errors)}};
    return a;
  }
  const PipelineSpec& spec = *parsed.spec;

  PolygonSoup soup;
  try {
    soup = read_polygon_soup_from_memory(mesh_bytes, *stored);
  } catch (const InputError& e) {
    if (e.code() == "unsupported-format") {
      a.error = ErrorCode::unsupported_mesh_format;
      a.detail = "this mesh format is not supported";
      return a;
    }
    a.error = ErrorCode::invalid_mesh;
    a.detail = "the mesh could not be read";
    a.extra = {{"errors", json::array({{{"pointer", "/mesh"}, {"code", e.code()}, {"message", e.what()}}})}};
    return a;
  }
  a.vertices = soup.num_vertices();
  a.faces = soup.num_faces();
  if (a.vertices > limits.max_vertices || a.faces > limits.max_faces) {
    a.error = ErrorCode::mesh_too_large;
    a.detail = "the mesh has " + std::to_string(a.vertices) + " vertices and " + std::to_string(a.faces) +
               " faces; the limits are " + std::to_string(limits.max_vertices) + " and " +
               std::to_string(limits.max_faces);
    a.extra = {{"limit_vertices", limits.max_vertices}, {"limit_faces", limits.max_faces}};
    return a;
  }
  ValidationReport report = validate_mesh(soup);
  if (!report.is_valid_disk()) {
    json errors = json::array();
    for (const auto& issue : report.issues)
      if (issue.severity == Severity::error)
        errors.push_back({{"pointer", "/mesh"}, {"code", issue.code}, {"message", issue.message}});
    a.error = ErrorCode::invalid_mesh;
    a.detail = "the mesh is not a topological disk (" + std::to_string(errors.size()) + " rule(s) broken)";
    a.extra = {{"errors", errors}, {"validation", codec::to_json(report)}};
    return a;
  }
  codec::SpecErrors fit = codec::check_spec_against_mesh(spec, soup);
  if (!fit.empty()) {
    a.error = ErrorCode::invalid_spec;
    a.detail = "the density spec does not fit the mesh";
    a.extra = {{"errors", errors_json(fit)}};
    return a;
  }
  return a;
}

RunSummary run_job_with_pipeline(const Job& job, const fs::path& dir, const ProgressSink& progress,
                                 std::stop_token stop) {
  PolygonSoup soup = read_polygon_soup_from_memory(read_file(dir / job.mesh_file), job.mesh_file);
  codec::SpecParse parsed = codec::parse_spec(read_file(dir / "spec.json"));
  if (!parsed.spec) throw InputError("invalid-spec", codec::describe(parsed.errors));
  PipelineResult result = run_pipeline(soup, *parsed.spec, progress, stop);

  // Quad files are written by core under their final extension, so into a scratch folder first.
  fs::path scratch = dir / ".partial";
  fs::remove_all(scratch);
  // main() keeps freed solver blocks in the heap; give them back once the job is over so an idle
  // server does not hold the last job's peak.
  malloc_trim(0);
  fs::create_directories(scratch);
  for (const char* format : {"obj", "vtk", "msh", "inp"}) {
    std::string name = std::string("result.") + format;
    write_quad_mesh((scratch / name).string(), result.quads);
    publish_file(scratch / name, dir / name);
  }
  write_file_atomic(dir / "report.json", codec::to_json(result.report).dump(2));
  write_file_atomic(dir / "trace.json", codec::to_json(result.trace).dump());
  fs::remove_all(scratch);
  return {result.report.ot_iterations, result.report.num_quads};
}

}  // namespace otquad::server
