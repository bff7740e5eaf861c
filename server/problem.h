#pragma once
// RFC 9457 problem details. Every error answer of the API is built here from an ErrorCode, and
// the code -> (status, type, title) mapping lives in exactly one table (problem.cpp), which
// proto/openapi.yaml documents.
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "server/http/http_types.h"

namespace otquad::server {

enum class ErrorCode {
  malformed_request,        // 400: unparsable JSON, missing multipart part, bad query value
  unauthorized,             // 401: missing or unknown bearer token
  not_found,                // 404: unknown route or job (also another key's job)
  method_not_allowed,       // 405
  not_finished,             // 409: result/trace/report of a job that has not succeeded
  idempotency_in_flight,    // 409: the original request with this Idempotency-Key is running
  length_required,          // 411: chunked or length-less upload
  payload_too_large,        // 413: body over --max-upload-mb
  mesh_too_large,           // 413: vertex or face count over the limit
  unsupported_encoding,     // 415: any request Content-Encoding
  unsupported_media_type,   // 415: not multipart/form-data
  unsupported_mesh_format,  // 415: mesh file extension the reader does not know
  invalid_spec,             // 422: density spec breaks the schema or does not fit the mesh
  invalid_mesh,             // 422: mesh is not a valid topological disk
  idempotency_mismatch,     // 422: Idempotency-Key reused with another payload
  too_many_streams,         // 429: open event streams at the cap
  queue_full,               // 503: bounded queue full
  draining,                 // 503: shutting down
  not_ready,                // 503: store or disk unusable
  internal,                 // 500: a bug; never with internal text
};

struct ProblemInfo {
  int status;
  std::string_view slug;   // type = kProblemTypeBase + slug
  std::string_view title;
};

inline constexpr std::string_view kProblemTypeBase = "https://otquad.example/problems/";

const ProblemInfo& problem_info(ErrorCode code);

// {type, title, status, detail, [instance]} plus any `extra` members (e.g. errors, limit).
nlohmann::json problem_json(ErrorCode code, const std::string& detail,
                            const nlohmann::json& extra = nlohmann::json::object());

// The response: status from the table, Content-Type application/problem+json.
HttpResponse problem_response(ErrorCode code, const std::string& detail,
                              const nlohmann::json& extra = nlohmann::json::object());

}  // namespace otquad::server
