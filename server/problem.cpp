#include "server/problem.h"

#include <array>

namespace otquad::server {
namespace {

struct Row {
  ErrorCode code;
  ProblemInfo info;
};

// The one table mapping error codes to HTTP answers (documented in proto/openapi.yaml).
constexpr std::array kTable{
    Row{ErrorCode::malformed_request, {400, "malformed-request", "Malformed request"}},
    Row{ErrorCode::unauthorized, {401, "unauthorized", "Missing or invalid API key"}},
    Row{ErrorCode::not_found, {404, "not-found", "Not found"}},
    Row{ErrorCode::method_not_allowed, {405, "method-not-allowed", "Method not allowed"}},
    Row{ErrorCode::not_finished, {409, "not-finished", "Job has not succeeded"}},
    Row{ErrorCode::idempotency_in_flight, {409, "idempotency-in-flight", "Original request still in flight"}},
    Row{ErrorCode::length_required, {411, "length-required", "Content-Length required"}},
    Row{ErrorCode::payload_too_large, {413, "payload-too-large", "Request body too large"}},
    Row{ErrorCode::mesh_too_large, {413, "mesh-too-large", "Mesh too large"}},
    Row{ErrorCode::unsupported_encoding, {415, "unsupported-encoding", "Content-Encoding not supported"}},
    Row{ErrorCode::unsupported_media_type, {415, "unsupported-media-type", "Unsupported media type"}},
    Row{ErrorCode::unsupported_mesh_format, {415, "unsupported-mesh-format", "Unsupported mesh format"}},
    Row{ErrorCode::invalid_spec, {422, "invalid-spec", "Invalid density spec"}},
    Row{ErrorCode::invalid_mesh, {422, "invalid-mesh", "Mesh is not a valid topological disk"}},
    Row{ErrorCode::idempotency_mismatch, {422, "idempotency-mismatch", "Idempotency-Key reused with another payload"}},
    Row{ErrorCode::too_many_streams, {429, "too-many-streams", "Too many open event streams"}},
    Row{ErrorCode::queue_full, {503, "queue-full", "Job queue is full"}},
    Row{ErrorCode::draining, {503, "draining", "Server is shutting down"}},
    Row{ErrorCode::not_ready, {503, "not-ready", "Server is not ready"}},
    Row{ErrorCode::internal, {500, "internal", "Internal server error"}},
};

}  // namespace

const ProblemInfo& problem_info(ErrorCode code) {
  for (const auto& row : kTable)
    if (row.code == code) return row.info;
  return kTable.back().info;
}

nlohmann::json problem_json(ErrorCode code, const std::string& detail, const nlohmann::json& extra) {
  const ProblemInfo& info = problem_info(code);
  nlohmann::json j = {{"type", std::string(kProblemTypeBase) + std::string(info.slug)},
                      {"title", info.title},
                      {"status", info.status},
                      {"detail", detail}};
  if (extra.is_object())
    for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  return j;
}

HttpResponse problem_response(ErrorCode code, const std::string& detail, const nlohmann::json& extra) {
  HttpResponse r;
  r.status = problem_info(code).status;
  r.content_type = "application/problem+json";
  r.body = problem_json(code, detail, extra).dump();
  if (r.status == 503 || r.status == 429) r.set_header("Retry-After", "5");
  return r;
}

}  // namespace otquad::server
