#pragma once
// The HTTP API of otquad-server (proto/openapi.yaml): routing, authentication, admission and
// the JSON answers. Independent of the HTTP library: it takes HttpRequest and gives HttpResponse.
#include <atomic>
#include <mutex>
#include <optional>
#include <set>
#include <string>

#include "server/artifacts.h"
#include "server/auth.h"
#include "server/config.h"
#include "server/event_log.h"
#include "server/http/http_types.h"
#include "server/job_runner.h"
#include "server/job_store.h"
#include "server/metrics.h"
#include "server/worker_pool.h"

namespace otquad::server {

struct ApiContext {
  const ServerConfig& config;
  JobStore& store;
  ArtifactStore& artifacts;
  EventLog& events;
  WorkerPool& workers;
  MetricsRegistry& metrics;
  const ApiKeys& keys;
  InputChecker check_input;
  const std::atomic<bool>& draining;
};

class Api {
 public:
  explicit Api(ApiContext context);

  // Before the body is read: encoding, length and readiness checks (see service.md).
  std::optional<HttpResponse> guard(const HttpRequest& request);
  HttpResponse handle(const HttpRequest& request);
  // Answers for library-level errors and exceptions: generic text, the details go to the log.
  HttpResponse error_response(const HttpRequest& request, int status, const std::string& what);

  int open_streams() const { return open_streams_.load(); }

 private:
  HttpResponse route(const HttpRequest& request, std::string& route_name);
  HttpResponse submit(const HttpRequest& request, const std::string& owner);
  HttpResponse get_job(const std::string& id, const std::string& owner);
  HttpResponse list_jobs(const HttpRequest& request, const std::string& owner);
  HttpResponse cancel_job(const std::string& id, const std::string& owner);
  HttpResponse events(const HttpRequest& request, const std::string& id, const std::string& owner);
  HttpResponse artifact(const HttpRequest& request, const std::string& id, const std::string& owner,
                        const std::string& kind);
  HttpResponse readyz();
  // The job when `owner` may see it (404 problem otherwise).
  std::optional<Job> visible_job(const std::string& id, const std::string& owner, HttpResponse& error);
  void finish(const HttpRequest& request, HttpResponse& response, const std::string& route_name);

  ApiContext ctx_;
  std::atomic<int> open_streams_{0};
  std::mutex idempotency_mutex_;
  std::set<std::string> idempotency_in_flight_;
};

// The OpenAPI document, embedded at build time from proto/openapi.yaml.
extern const char* const kOpenApiYaml;

}  // namespace otquad::server
