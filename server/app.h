#pragma once
// The whole service assembled from its parts: store, artifacts, events, workers, API, HTTP.
// main.cpp builds one with the core pipeline; tests build one with fakes.
#include <atomic>
#include <memory>
#include <mutex>
#include <thread>

#include "server/config.h"
#include "server/job_runner.h"

namespace otquad::server {

class App {
 public:
  // Opens the store (recovering jobs left running), sweeps orphan folders. Throws on a bad data
  // folder, an unreadable key file, ...
  App(ServerConfig config, JobRunner runner, InputChecker check_input);
  ~App();

  bool bind();    // false when the listen address is taken
  int port() const;
  void run();     // starts the workers and serves until shutdown() has finished
  // SIGTERM: readyz/POST 503, no new claims, running jobs get the drain budget and are then
  // stopped and re-queued, streams close, the listener stops. Thread-safe, idempotent.
  void shutdown();

 private:
  struct Parts;
  std::unique_ptr<Parts> parts_;
};

}  // namespace otquad::server
