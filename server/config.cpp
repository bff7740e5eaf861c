#include "server/config.h"

#include <algorithm>
#include <charconv>
#include <thread>

namespace otquad::server {
namespace {

struct Option {
  const char* name;
  const char* value_name;
  const char* help;
};

// Order = order in --help.
constexpr Option kOptions[] = {
    {"listen", "HOST:PORT", "address to listen on (default 127.0.0.1:8080; port 0 = any free port)"},
    {"data-dir", "DIR", "job store and artifacts (default ./otquad-data)"},
    {"workers", "N", "concurrent jobs (default: number of cores)"},
    {"max-upload-mb", "N", "request body limit in MiB; larger bodies get 413 unread (default 64)"},
    {"max-vertices", "N", "mesh vertex limit, 413 above (default 2000000)"},
    {"max-faces", "N", "mesh face limit, 413 above (default 4000000)"},
    {"job-timeout-s", "N", "per-job time limit; failed with time_limit_exceeded (default 600)"},
    {"api-keys", "FILE", "file of API keys, one per line as `name:token` or `token`; "
                         "when set every /v1 request needs `Authorization: Bearer <token>`"},
    {"cors-origin", "ORIGIN", "allow this browser origin (e.g. https://app.example, or *)"},
    {"queue-max", "N", "queued jobs before POST /v1/jobs answers 503 (default 64)"},
    {"max-attempts", "N", "starts of a job before it fails with worker_lost (default 3)"},
    {"drain-timeout-s", "N", "on SIGTERM, running jobs finish within N s or are re-queued (default 20)"},
    {"retention-s", "N", "finished jobs and their files expire after N s (default 604800)"},
    {"max-streams", "N", "open event streams, 429 above (default 16)"},
    {"http-threads", "N", "HTTP connection threads (default max-streams + 16)"},
    {"sse-heartbeat-s", "N", "keep-alive comment interval on event streams (default 15)"},
    {"sse-progress-ms", "N", "minimum interval between progress events of a job (default 200)"},
    {"log-level", "LEVEL", "trace, debug, info, warn, error (default info)"},
};

std::string env_name(const std::string& flag) {
  std::string out = "OTQUAD_";
  for (char c : flag) out += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

bool parse_int(const std::string& text, int min, int& out) {
  int value = 0;
  auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || value < min) return false;
  out = value;
  return true;
}

// Applies one setting; returns an error message or "".
std::string apply(ServerConfig& c, const std::string& name, const std::string& value) {
  auto integer = [&](int& field, int min) -> std::string {
    if (!parse_int(value, min, field))
      return "--" + name + " needs an integer >= " + std::to_string(min) + ", got '" + value + "'";
    return "";
  };
  if (name == "listen") {
    auto colon = value.rfind(':');
    int port = 0;
    if (colon == std::string::npos || colon == 0 || !parse_int(value.substr(colon + 1), 0, port) ||
        port > 65535)
      return "--listen needs HOST:PORT, got '" + value + "'";
    c.host = value.substr(0, colon);
    c.port = port;
    return "";
  }
  if (name == "data-dir") { c.data_dir = value; return value.empty() ? "--data-dir is empty" : ""; }
  if (name == "workers") return integer(c.workers, 0);
  if (name == "max-upload-mb") return integer(c.max_upload_mb, 1);
  if (name == "max-vertices") return integer(c.max_vertices, 3);
  if (name == "max-faces") return integer(c.max_faces, 1);
  if (name == "job-timeout-s") return integer(c.job_timeout_s, 1);
  if (name == "api-keys") { c.api_keys_file = value; return ""; }
  if (name == "cors-origin") { c.cors_origin = value; return ""; }
  if (name == "queue-max") return integer(c.queue_max, 1);
  if (name == "max-attempts") return integer(c.max_attempts, 1);
  if (name == "drain-timeout-s") return integer(c.drain_timeout_s, 0);
  if (name == "retention-s") return integer(c.retention_s, 1);
  if (name == "max-streams") return integer(c.max_streams, 1);
  if (name == "http-threads") return integer(c.http_threads, 0);
  if (name == "sse-heartbeat-s") return integer(c.sse_heartbeat_s, 1);
  if (name == "sse-progress-ms") return integer(c.sse_progress_ms, 0);
  if (name == "log-level") {
    static const char* levels[] = {"trace", "debug", "info", "warn", "error"};
    if (std::none_of(std::begin(levels), std::end(levels), [&](const char* l) { return value == l; }))
      return "--log-level must be trace, debug, info, warn or error";
    c.log_level = value;
    return "";
  }
  return "unknown option --" + name;
}

}  // namespace

int ServerConfig::effective_workers() const {
  if (workers > 0) return workers;
  return std::max(1u, std::thread::hardware_concurrency());
}

int ServerConfig::effective_http_threads() const {
  return http_threads > 0 ? http_threads : max_streams + 16;
}

std::string help_text() {
  std::string out =
      "otquad-server: HTTP job service turning triangle disks into density-controlled quad meshes.\n\n"
      "Usage: otquad-server [--option value ...]\n"
      "Every option can also be set as the environment variable OTQUAD_<NAME> (upper case, '-' -> '_',\n"
      "e.g. OTQUAD_MAX_UPLOAD_MB=32); a flag wins over the environment.\n\nOptions:\n";
  for (const auto& o : kOptions) {
    std::string left = std::string("  --") + o.name + " " + o.value_name;
    if (left.size() < 28) left.resize(28, ' ');
    else left += "\n" + std::string(28, ' ');
    out += left + o.help + "\n";
  }
  out += "  --help                    this text\n\n"
         "Signals: SIGTERM/SIGINT drain (readyz 503, new jobs refused, running jobs finish within\n"
         "--drain-timeout-s or are re-queued) and exit 0. API contract: GET /v1/openapi.yaml.\n";
  return out;
}

ConfigResult parse_config(const std::vector<std::string>& args,
                          const std::function<std::optional<std::string>(const std::string&)>& env) {
  ConfigResult result;
  ServerConfig c;
  for (const auto& o : kOptions) {
    if (auto value = env(env_name(o.name))) {
      std::string error = apply(c, o.name, *value);
      if (!error.empty()) {
        result.message = env_name(o.name) + ": " + error;
        result.exit_code = 2;
        return result;
      }
    }
  }
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string arg = args[i];
    if (arg == "--help" || arg == "-h") {
      result.message = help_text();
      return result;
    }
    if (arg.rfind("--", 0) != 0) {
      result.message = "unexpected argument '" + arg + "' (see --help)";
      result.exit_code = 2;
      return result;
    }
    std::string name = arg.substr(2), value;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    } else if (i + 1 < args.size()) {
      value = args[++i];
    } else {
      result.message = "--" + name + " needs a value (see --help)";
      result.exit_code = 2;
      return result;
    }
    std::string error = apply(c, name, value);
    if (!error.empty()) {
      result.message = error + " (see --help)";
      result.exit_code = 2;
      return result;
    }
  }
  result.config = c;
  return result;
}

}  // namespace otquad::server
