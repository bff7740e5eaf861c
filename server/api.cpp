#include "server/api.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <filesystem>

#include "server/ids.h"
#include "server/problem.h"

namespace otquad::server {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::vector<double> kLatencyBuckets = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 5};

HttpResponse json_response(int status, const json& body) {
  HttpResponse r;
  r.status = status;
  r.content_type = "application/json";
  r.body = body.dump();
  return r;
}

// A succeeded job's problems in words (the report's "warnings"), so a client polling the job
// sees them without fetching the report. A report that cannot be read (the fake runner of the
// service tests writes none) gives an empty list.
json warnings_in_report_file(const std::filesystem::path& report_path) {
  std::error_code ec;
  if (!std::filesystem::exists(report_path, ec)) return json::array();
  try {
    const json report = json::parse(read_file(report_path));
    if (auto it = report.find("warnings"); it != report.end() && it->is_array()) return *it;
  } catch (const std::exception& e) {
    spdlog::warn("report {} unreadable: {}", report_path.string(), e.what());
  }
  return json::array();
}

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '/') { ++i; continue; }
    auto j = path.find('/', i);
    if (j == std::string::npos) j = path.size();
    out.push_back(path.substr(i, j - i));
    i = j;
  }
  return out;
}

bool parse_i64(const std::string& s, std::int64_t& out, int base = 10) {
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out, base);
  return ec == std::errc() && end == s.data() + s.size();
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

struct ResultFormat {
  const char* name;
  const char* content_type;
};
constexpr ResultFormat kResultFormats[] = {
    {"obj", "model/obj"}, {"vtk", "text/plain; charset=utf-8"},
    {"msh", "text/plain; charset=utf-8"}, {"inp", "text/plain; charset=utf-8"}};

}  // namespace

Api::Api(ApiContext context) : ctx_(std::move(context)) {
  ctx_.metrics.gauge("otquad_sse_streams", "Open event streams", [this] { return open_streams_.load(); });
  ctx_.metrics.gauge("otquad_resident_memory_bytes", "Resident set size", [] { return resident_memory_bytes(); });
  ctx_.metrics.gauge("otquad_jobs_queued", "Jobs waiting for a worker", [this] {
    try {
      return static_cast<double>(ctx_.store.count(JobState::queued));
    } catch (const std::exception&) {
      return -1.0;
    }
  });
  ctx_.metrics.gauge("otquad_draining", "1 while shutting down", [this] { return ctx_.draining ? 1.0 : 0.0; });
}

std::optional<HttpResponse> Api::guard(const HttpRequest& request) {
  std::optional<HttpResponse> answer;
  auto encoding = request.header("content-encoding");
  auto transfer = request.header("transfer-encoding");
  auto length = request.header("content-length");
  // A compressed body could inflate without bound inside the HTTP library: refuse them all.
  if (encoding && lower(*encoding) != "identity") {
    answer = problem_response(ErrorCode::unsupported_encoding,
                              "request bodies must not be compressed (Content-Encoding: " + *encoding + ")");
  } else if (transfer && lower(*transfer).find("chunked") != std::string::npos) {
    answer = problem_response(ErrorCode::length_required,
                              "send the body with a Content-Length (chunked uploads are not accepted)");
  } else if (length) {
    std::int64_t n = -1;
    if (!parse_i64(*length, n) || n < 0) {
      answer = problem_response(ErrorCode::malformed_request, "Content-Length is not a number");
    } else if (static_cast<std::uint64_t>(n) > ctx_.config.max_upload_bytes()) {
      answer = problem_response(ErrorCode::payload_too_large,
                                "the body has " + std::to_string(n) + " bytes; the limit is " +
                                    std::to_string(ctx_.config.max_upload_mb) + " MiB",
                                {{"limit_bytes", ctx_.config.max_upload_bytes()}});
    }
  } else if (request.method == "POST" || request.method == "PUT" || request.method == "PATCH") {
    answer = problem_response(ErrorCode::length_required, "a request body needs a Content-Length");
  }
  if (!answer && ctx_.draining && request.method == "POST")
    answer = problem_response(ErrorCode::draining, "the server is shutting down; retry on another instance");
  if (answer) finish(request, *answer, "guard");
  return answer;
}

HttpResponse Api::error_response(const HttpRequest& request, int status, const std::string& what) {
  HttpResponse r;
  switch (status) {
    case 400: r = problem_response(ErrorCode::malformed_request, "the request could not be parsed"); break;
    case 404: r = problem_response(ErrorCode::not_found, "no such resource"); break;
    case 413: r = problem_response(ErrorCode::payload_too_large, "the request is too large"); break;
    case 414: r = problem_response(ErrorCode::malformed_request, "the request URI is too long"); r.status = 414; break;
    case 416: r = problem_response(ErrorCode::malformed_request, "the requested range is not satisfiable"); r.status = 416; break;
    default:
      if (!what.empty()) spdlog::error("request {} {} {}: {}", request.request_id, request.method, request.path, what);
      r = problem_response(ErrorCode::internal, "internal error (request " + request.request_id + ")");
      if (status >= 400 && status < 600 && status != 500) r.status = status;
  }
  if (!ctx_.config.cors_origin.empty()) r.set_header("Access-Control-Allow-Origin", ctx_.config.cors_origin);
  return r;
}

void Api::finish(const HttpRequest& request, HttpResponse& response, const std::string& route_name) {
  if (!ctx_.config.cors_origin.empty()) {
    response.set_header("Access-Control-Allow-Origin", ctx_.config.cors_origin);
    response.set_header("Access-Control-Expose-Headers", "Location, Retry-After");
    if (ctx_.config.cors_origin != "*") response.set_header("Vary", "Origin");
  }
  response.set_header("X-Request-Id", request.request_id);
  ctx_.metrics
      .counter("otquad_http_requests_total", "HTTP requests by route, method and status",
               {{"route", route_name}, {"method", request.method}, {"code", std::to_string(response.status)}})
      .inc();
}

HttpResponse Api::handle(const HttpRequest& request) {
  auto started = std::chrono::steady_clock::now();
  std::string route_name = "unknown";
  HttpResponse response;
  try {
    response = route(request, route_name);
  } catch (const std::exception& e) {
    spdlog::error("request {} {} {}: {}", request.request_id, request.method, request.path, e.what());
    response = problem_response(ErrorCode::internal, "internal error (request " + request.request_id + ")");
  }
  finish(request, response, route_name);
  if (!response.stream)
    ctx_.metrics
        .histogram("otquad_http_request_duration_seconds", "Time to answer, by route", kLatencyBuckets,
                   {{"route", route_name}})
        .observe(std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
  return response;
}

HttpResponse Api::route(const HttpRequest& request, std::string& route_name) {
  const auto parts = split_path(request.path);
  const std::string& m = request.method;

  if (m == "OPTIONS") {
    route_name = "preflight";
    HttpResponse r;
    r.status = 204;
    if (!ctx_.config.cors_origin.empty()) {
      r.set_header("Access-Control-Allow-Methods", "GET, POST, DELETE, OPTIONS");
      r.set_header("Access-Control-Allow-Headers", "Authorization, Content-Type, Idempotency-Key, Last-Event-ID");
      r.set_header("Access-Control-Max-Age", "600");
    }
    return r;
  }
  auto only = [&](const char* method) -> std::optional<HttpResponse> {
    if (m == method) return std::nullopt;
    auto r = problem_response(ErrorCode::method_not_allowed, m + " is not allowed here");
    r.set_header("Allow", method);
    return r;
  };

  if (parts.size() == 1 && parts[0] == "healthz") {
    route_name = "/healthz";
    if (auto r = only("GET")) return *r;
    return json_response(200, {{"status", "ok"}});
  }
  if (parts.size() == 1 && parts[0] == "readyz") {
    route_name = "/readyz";
    if (auto r = only("GET")) return *r;
    return readyz();
  }
  if (parts.size() == 1 && parts[0] == "metrics") {
    route_name = "/metrics";
    if (auto r = only("GET")) return *r;
    HttpResponse r;
    r.content_type = "text/plain; version=0.0.4; charset=utf-8";
    r.body = ctx_.metrics.render();
    return r;
  }
  if (parts.size() == 2 && parts[0] == "v1" && parts[1] == "openapi.yaml") {
    route_name = "/v1/openapi.yaml";
    if (auto r = only("GET")) return *r;
    HttpResponse r;
    r.content_type = "application/yaml";
    r.body = kOpenApiYaml;
    return r;
  }
  if (parts.empty() || parts[0] != "v1" || parts.size() < 2 || parts[1] != "jobs" || parts.size() > 4) {
    route_name = "unknown";
    return problem_response(ErrorCode::not_found, "no such resource");
  }

  // Every /v1/jobs route needs a key when keys are configured.
  auto owner = ctx_.keys.owner_for(request.header("authorization"));
  if (!owner) {
    route_name = "auth";
    auto r = problem_response(ErrorCode::unauthorized, "send `Authorization: Bearer <API key>`");
    r.set_header("WWW-Authenticate", "Bearer");
    return r;
  }

  if (parts.size() == 2) {
    route_name = "/v1/jobs";
    if (m == "POST") return submit(request, *owner);
    if (auto r = only("GET")) {
      r->set_header("Allow", "GET, POST");
      return *r;
    }
    return list_jobs(request, *owner);
  }
  const std::string& id = parts[2];
  if (parts.size() == 3) {
    route_name = "/v1/jobs/{id}";
    if (m == "DELETE") return cancel_job(id, *owner);
    if (auto r = only("GET")) {
      r->set_header("Allow", "GET, DELETE");
      return *r;
    }
    return get_job(id, *owner);
  }
  const std::string& leaf = parts[3];
  if (leaf == "events" || leaf == "result" || leaf == "trace" || leaf == "report") {
    route_name = "/v1/jobs/{id}/" + leaf;
    if (auto r = only("GET")) return *r;
    if (leaf == "events") return events(request, id, *owner);
    return artifact(request, id, *owner, leaf);
  }
  route_name = "unknown";
  return problem_response(ErrorCode::not_found, "no such resource");
}

HttpResponse Api::readyz() {
  if (ctx_.draining) return problem_response(ErrorCode::draining, "the server is shutting down");
  if (!ctx_.store.healthy()) return problem_response(ErrorCode::not_ready, "the job store is unusable");
  if (!ctx_.artifacts.usable()) return problem_response(ErrorCode::not_ready, "the data folder is unusable or full");
  if (ctx_.store.count(JobState::queued) >= ctx_.config.queue_max)
    return problem_response(ErrorCode::queue_full, "the job queue is full");
  return json_response(200, {{"status", "ready"}});
}

std::optional<Job> Api::visible_job(const std::string& id, const std::string& owner, HttpResponse& error) {
  if (is_valid_job_id(id)) {
    auto job = ctx_.store.get(id);
    if (job && (!ctx_.keys.enabled() || job->owner == owner)) return job;
  }
  // Another key's job looks exactly like a missing one.
  error = problem_response(ErrorCode::not_found, "no job with this id");
  return std::nullopt;
}

HttpResponse Api::submit(const HttpRequest& request, const std::string& owner) {
  auto content_type = request.header("content-type").value_or("");
  if (lower(content_type).rfind("multipart/form-data", 0) != 0)
    return problem_response(ErrorCode::unsupported_media_type,
                            "send multipart/form-data with the parts `mesh` and `spec`");
  const HttpPart* mesh = request.part("mesh");
  const HttpPart* spec = request.part("spec");
  if (!mesh) return problem_response(ErrorCode::malformed_request, "the multipart part `mesh` is missing");
  if (mesh->filename.empty())
    return problem_response(ErrorCode::malformed_request,
                            "the `mesh` part needs a filename whose extension names its format (e.g. face.obj)");
  const std::string spec_text = spec ? spec->content : std::string("{}");

  if (ctx_.store.count(JobState::queued) >= ctx_.config.queue_max) {
    auto r = problem_response(ErrorCode::queue_full,
                              "the queue holds " + std::to_string(ctx_.config.queue_max) + " jobs; retry later");
    r.set_header("Retry-After", "10");
    return r;
  }

  // Idempotency-Key: replay, conflict or mismatch (IETF draft semantics).
  std::string idem = request.header("idempotency-key").value_or("");
  if (idem.size() > 255) return problem_response(ErrorCode::malformed_request, "Idempotency-Key is longer than 255 characters");
  std::string hash = hex64(fnv1a64(spec_text, fnv1a64(mesh->content, fnv1a64(mesh->filename))));
  std::string flight_key = owner + "\n" + idem;
  struct FlightGuard {
    Api* api;
    std::string key;
    ~FlightGuard() {
      if (key.empty()) return;
      std::lock_guard lock(api->idempotency_mutex_);
      api->idempotency_in_flight_.erase(key);
    }
  } flight{this, ""};
  if (!idem.empty()) {
    {
      std::lock_guard lock(idempotency_mutex_);
      if (!idempotency_in_flight_.insert(flight_key).second)
        return problem_response(ErrorCode::idempotency_in_flight, "a request with this Idempotency-Key is still being processed");
    }
    flight.key = flight_key;
    if (auto existing = ctx_.store.find_by_idempotency_key(owner, idem)) {
      if (existing->payload_hash != hash)
        return problem_response(ErrorCode::idempotency_mismatch, "this Idempotency-Key was used with another payload");
      HttpResponse r = json_response(202, job_json(*existing, ctx_.events.live_progress(existing->id)));
      r.set_header("Location", "/v1/jobs/" + existing->id);
      r.set_header("Idempotent-Replayed", "true");
      return r;
    }
  }

  Admission admission = ctx_.check_input(mesh->content, mesh->filename, spec_text,
                                         {ctx_.config.max_vertices, ctx_.config.max_faces});
  if (admission.error) return problem_response(*admission.error, admission.detail, admission.extra);

  Job job;
  job.id = random_id128();
  job.owner = owner;
  job.created_at = unix_now();
  job.mesh_filename = fs::path(mesh->filename).filename().string().substr(0, 255);
  job.mesh_file = admission.stored_name;
  job.input_vertices = admission.vertices;
  job.input_faces = admission.faces;
  job.idempotency_key = idem;
  job.payload_hash = hash;
  // Durable before the answer: files first (atomically), then the row.
  ctx_.artifacts.create_job_dir(job.id, {{job.mesh_file, mesh->content}, {"spec.json", spec_text}});
  try {
    ctx_.store.insert(job);
  } catch (...) {
    ctx_.artifacts.remove_job(job.id);
    throw;
  }
  ctx_.events.publish_state(job);
  ctx_.workers.notify();
  ctx_.metrics.counter("otquad_jobs_submitted_total", "Jobs accepted").inc();
  spdlog::info("job {} queued ({} vertices, {} faces)", job.id, job.input_vertices, job.input_faces);
  HttpResponse r = json_response(202, job_json(job));
  r.set_header("Location", "/v1/jobs/" + job.id);
  return r;
}

HttpResponse Api::get_job(const std::string& id, const std::string& owner) {
  HttpResponse error;
  auto job = visible_job(id, owner, error);
  if (!job) return error;
  std::optional<JobProgress> live;
  if (job->state == JobState::running) live = ctx_.events.live_progress(id);
  nlohmann::json body = job_json(*job, live);
  if (job->state == JobState::succeeded) body["warnings"] = warnings_in_report_file(ctx_.artifacts.job_dir(id) / "report.json");
  return json_response(200, body);
}

HttpResponse Api::list_jobs(const HttpRequest& request, const std::string& owner) {
  std::int64_t page_size = 20, before = 0;
  if (auto v = request.query_value("page_size")) {
    if (!parse_i64(*v, page_size) || page_size < 1 || page_size > 100)
      return problem_response(ErrorCode::malformed_request, "page_size must be an integer from 1 to 100");
  }
  if (auto v = request.query_value("page_token")) {
    if (!parse_i64(*v, before, 16) || before <= 0)
      return problem_response(ErrorCode::malformed_request, "page_token is not one this server gave out");
  }
  auto jobs = ctx_.store.list(owner, !ctx_.keys.enabled(), before, static_cast<int>(page_size) + 1);
  json items = json::array();
  json next = nullptr;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (static_cast<std::int64_t>(i) == page_size) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%llx", static_cast<unsigned long long>(jobs[i - 1].seq));
      next = buf;
      break;
    }
    items.push_back(job_json(jobs[i], jobs[i].state == JobState::running
                                          ? ctx_.events.live_progress(jobs[i].id)
                                          : std::nullopt));
  }
  return json_response(200, {{"jobs", items}, {"next_page_token", next}});
}

HttpResponse Api::cancel_job(const std::string& id, const std::string& owner) {
  HttpResponse error;
  auto job = visible_job(id, owner, error);
  if (!job) return error;
  switch (ctx_.workers.cancel(id)) {
    case CancelResult::cancelled: {
      auto now = ctx_.store.get(id);
      return json_response(200, job_json(now ? *now : *job));
    }
    case CancelResult::stopping: {
      auto now = ctx_.store.get(id);
      return json_response(202, job_json(now ? *now : *job, ctx_.events.live_progress(id)));
    }
    case CancelResult::not_active: break;
  }
  // Already finished (or between a restart's recovery and a claim): nothing to stop.
  auto now = ctx_.store.get(id);
  return json_response(200, job_json(now ? *now : *job));
}

HttpResponse Api::events(const HttpRequest& request, const std::string& id, const std::string& owner) {
  HttpResponse error;
  auto job = visible_job(id, owner, error);
  if (!job) return error;
  int open = open_streams_.fetch_add(1) + 1;
  if (open > ctx_.config.max_streams) {
    open_streams_.fetch_sub(1);
    auto r = problem_response(ErrorCode::too_many_streams,
                              "at most " + std::to_string(ctx_.config.max_streams) + " event streams may be open");
    r.set_header("Retry-After", "5");
    return r;
  }
  ctx_.events.ensure(*job);
  std::int64_t last_id = 0;
  if (auto v = request.header("last-event-id")) {
    if (!parse_i64(*v, last_id)) last_id = 0;
  }
  struct StreamState {
    std::int64_t last_id;
    bool ended = false;
    bool sent_retry = false;
    std::chrono::steady_clock::time_point last_write = std::chrono::steady_clock::now();
  };
  auto state = std::make_shared<StreamState>(StreamState{last_id});
  auto heartbeat = std::chrono::seconds(ctx_.config.sse_heartbeat_s);
  EventLog& log = ctx_.events;
  const std::atomic<bool>& draining = ctx_.draining;
  HttpResponse r;
  r.content_type = "text/event-stream";
  r.set_header("Cache-Control", "no-store");
  r.set_header("X-Accel-Buffering", "no");
  r.stream = [state, heartbeat, &log, &draining, id](const ChunkWriter& write) {
    if (state->ended) return false;
    if (!state->sent_retry) {
      state->sent_retry = true;
      if (!write("retry: 2000\n\n")) return false;
    }
    // Wake at least once a second to notice a drain and to send heartbeats on time.
    auto events = log.wait(id, state->last_id, std::min<std::chrono::milliseconds>(heartbeat, std::chrono::seconds(1)));
    std::string out;
    for (const auto& e : events) {
      out += "id: " + std::to_string(e.id) + "\nevent: " + e.type + "\ndata: " + e.data + "\n\n";
      state->last_id = e.id;
      if (e.type == "done") state->ended = true;
    }
    auto now = std::chrono::steady_clock::now();
    if (out.empty() && now - state->last_write >= heartbeat) out = ": keep-alive\n\n";
    if (!out.empty()) {
      if (!write(out)) return false;
      state->last_write = now;
    }
    if (draining || log.closed()) return false;
    return !state->ended;
  };
  r.on_stream_end = [this] { open_streams_.fetch_sub(1); };
  return r;
}

HttpResponse Api::artifact(const HttpRequest& request, const std::string& id, const std::string& owner,
                           const std::string& kind) {
  HttpResponse error;
  auto job = visible_job(id, owner, error);
  if (!job) return error;
  std::string file_name, content_type = "application/json";
  if (kind == "result") {
    std::string format = request.query_value("format").value_or("obj");
    const ResultFormat* found = nullptr;
    for (const auto& f : kResultFormats)
      if (format == f.name) found = &f;
    if (!found) return problem_response(ErrorCode::malformed_request, "format must be obj, vtk, msh or inp");
    file_name = std::string("result.") + found->name;
    content_type = found->content_type;
  } else {
    file_name = kind + ".json";
  }
  if (job->state != JobState::succeeded)
    return problem_response(ErrorCode::not_finished, std::string("the job is ") + to_string(job->state),
                            {{"state", to_string(job->state)}});
  fs::path path = ctx_.artifacts.job_dir(job->id) / file_name;
  if (!fs::exists(path)) {
    spdlog::error("job {} succeeded but {} is missing", job->id, file_name);
    return problem_response(ErrorCode::internal, "the artifact is missing (request " + request.request_id + ")");
  }
  HttpResponse r;
  r.content_type = content_type;
  r.file_path = path.string();
  if (kind == "result")
    r.set_header("Content-Disposition", "attachment; filename=\"" + job->id + "." + file_name.substr(7) + "\"");
  return r;
}

}  // namespace otquad::server
