#include "server/app.h"

#include <spdlog/spdlog.h>

#include <condition_variable>
#include <filesystem>
#include <set>

#include "server/api.h"
#include "server/artifacts.h"
#include "server/auth.h"
#include "server/event_log.h"
#include "server/http/http_server.h"
#include "server/job_store.h"
#include "server/metrics.h"
#include "server/worker_pool.h"

namespace otquad::server {

struct App::Parts {
  ServerConfig config;
  std::atomic<bool> draining{false};
  ApiKeys keys;
  MetricsRegistry metrics;
  std::unique_ptr<JobStore> store;
  std::unique_ptr<ArtifactStore> artifacts;
  std::unique_ptr<EventLog> events;
  std::unique_ptr<WorkerPool> workers;
  std::unique_ptr<Api> api;
  std::unique_ptr<HttpServer> http;
  std::jthread retention;
  std::mutex shutdown_mutex;
  bool shut_down = false;

  void expire_loop(std::stop_token stop) {
    std::mutex m;
    std::condition_variable_any cv;
    auto every = std::chrono::seconds(std::clamp(config.retention_s / 4, 1, 60));
    while (!stop.stop_requested()) {
      try {
        for (const auto& id : store->expire(unix_now() - config.retention_s)) {
          artifacts->remove_job(id);
          events->forget(id);
          metrics.counter("otquad_jobs_expired_total", "Finished jobs removed by retention").inc();
        }
      } catch (const std::exception& e) {
        spdlog::error("retention sweep failed: {}", e.what());
      }
      std::unique_lock lock(m);
      cv.wait_for(lock, stop, every, [] { return false; });
    }
  }
};

App::App(ServerConfig config, JobRunner runner, InputChecker check_input) : parts_(new Parts) {
  Parts& p = *parts_;
  p.config = std::move(config);
  if (!p.config.api_keys_file.empty()) p.keys = ApiKeys::load(p.config.api_keys_file);
  std::filesystem::create_directories(p.config.data_dir);
  p.artifacts = std::make_unique<ArtifactStore>(p.config.data_dir);
  p.store = open_sqlite_job_store((std::filesystem::path(p.config.data_dir) / "jobs.sqlite").string());
  RecoveryCounts recovered = p.store->recover(p.config.max_attempts, unix_now());
  auto ids = p.store->all_ids();
  int swept = p.artifacts->sweep(std::set<std::string>(ids.begin(), ids.end()));
  spdlog::info("store: {} jobs, {} queued, {} re-queued after a lost run, {} failed with worker_lost, {} orphan folders removed",
               ids.size(), recovered.queued, recovered.requeued, recovered.worker_lost, swept);
  p.events = std::make_unique<EventLog>(std::chrono::milliseconds(p.config.sse_progress_ms));
  p.workers = std::make_unique<WorkerPool>(
      WorkerPoolOptions{p.config.effective_workers(), std::chrono::seconds(p.config.job_timeout_s)},
      *p.store, *p.artifacts, *p.events, p.metrics, std::move(runner));
  p.api = std::make_unique<Api>(ApiContext{p.config, *p.store, *p.artifacts, *p.events, *p.workers, p.metrics,
                                           p.keys, std::move(check_input), p.draining});
  HttpServerOptions http;
  http.host = p.config.host;
  http.port = p.config.port;
  http.threads = p.config.effective_http_threads();
  // The guard answers 413 first; this is the library's own backstop (+1 MiB for multipart framing).
  http.max_payload_bytes = p.config.max_upload_bytes() + (1u << 20);
  Api* api = p.api.get();
  p.http = std::make_unique<HttpServer>(
      http, HttpHooks{[api](const HttpRequest& r) { return api->guard(r); },
                      [api](const HttpRequest& r) { return api->handle(r); },
                      [api](const HttpRequest& r, int status, const std::string& what) {
                        return api->error_response(r, status, what);
                      }});
}

App::~App() { shutdown(); }

bool App::bind() { return parts_->http->bind(); }
int App::port() const { return parts_->http->port(); }

void App::run() {
  Parts& p = *parts_;
  p.workers->start();
  p.retention = std::jthread([&p](std::stop_token stop) { p.expire_loop(stop); });
  spdlog::info("listening on {}:{} ({} workers)", p.config.host, port(), p.config.effective_workers());
  p.http->run();
}

void App::shutdown() {
  Parts& p = *parts_;
  std::lock_guard lock(p.shutdown_mutex);
  if (p.shut_down) return;
  p.shut_down = true;
  p.draining = true;
  spdlog::info("draining: {} running jobs get {} s", p.workers->running(), p.config.drain_timeout_s);
  p.workers->drain(std::chrono::seconds(p.config.drain_timeout_s));
  p.events->close_all();
  // Streams notice the drain within a second; give them that long to say goodbye.
  for (int i = 0; i < 30 && p.api->open_streams() > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  if (p.retention.joinable()) {
    p.retention.request_stop();
    p.retention.join();
  }
  p.http->stop();
  spdlog::info("drained");
}

}  // namespace otquad::server
