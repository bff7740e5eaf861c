#pragma once
// Server configuration: every setting is a flag `--name value` and the environment variable
// OTQUAD_NAME (upper case, '-' -> '_'); a flag wins over the environment.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace otquad::server {

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string data_dir = "./otquad-data";
  int workers = 0;                 // 0: one per core
  int max_upload_mb = 64;          // request body limit
  int max_vertices = 2'000'000;    // admission limit on the mesh (413 above)
  int max_faces = 4'000'000;
  int job_timeout_s = 600;         // per-job deadline -> failed/time_limit_exceeded
  std::string api_keys_file;       // empty: no authentication
  std::string cors_origin;         // empty: no CORS headers
  int queue_max = 64;              // queued jobs before POST answers 503
  int max_attempts = 3;            // runs a job may start before it fails with worker_lost
  int drain_timeout_s = 20;        // SIGTERM: running jobs get this long before being re-queued
  int retention_s = 7 * 24 * 3600; // finished jobs expire after this long
  int max_streams = 16;            // open SSE streams
  int http_threads = 0;            // 0: max_streams + 16
  int sse_heartbeat_s = 15;
  int sse_progress_ms = 200;       // at most one progress event per job per this interval
  std::string log_level = "info";

  std::uint64_t max_upload_bytes() const { return std::uint64_t(max_upload_mb) << 20; }
  int effective_workers() const;
  int effective_http_threads() const;
};

struct ConfigResult {
  std::optional<ServerConfig> config;  // empty: print `message` and exit with `exit_code`
  std::string message;
  int exit_code = 0;
};

// `env` looks a variable up (getenv in main, a map in tests).
ConfigResult parse_config(const std::vector<std::string>& args,
                          const std::function<std::optional<std::string>(const std::string&)>& env);

std::string help_text();

}  // namespace otquad::server
