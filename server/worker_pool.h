#pragma once
// Workers claiming jobs from the store and running them through the JobRunner, each with its own
// progress sink and std::stop_token. The token fires on cancel, on the job's deadline and when a
// drain runs out of time; which of the three decides the outcome (cancelled, failed with
// time_limit_exceeded, re-queued).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "server/artifacts.h"
#include "server/event_log.h"
#include "server/job_runner.h"
#include "server/job_store.h"
#include "server/metrics.h"

namespace otquad::server {

struct WorkerPoolOptions {
  int workers = 1;
  std::chrono::milliseconds job_timeout{600'000};
};

enum class CancelResult { cancelled, stopping, not_active };

class WorkerPool {
 public:
  WorkerPool(WorkerPoolOptions options, JobStore& store, ArtifactStore& artifacts, EventLog& events,
             MetricsRegistry& metrics, JobRunner runner);
  ~WorkerPool();

  void start();
  void notify();  // a job was queued
  // queued -> cancelled now; running -> its stop token fires (state follows when it stops).
  CancelResult cancel(const std::string& id);
  int running() const;
  // Stops claiming, gives running jobs `budget` to finish, then stops them (they go back to the
  // queue) and joins the threads.
  void drain(std::chrono::milliseconds budget);

 private:
  enum class StopReason { none, cancel, deadline, drain };
  struct Running {
    std::stop_source source;
    std::atomic<StopReason> reason{StopReason::none};
    std::chrono::steady_clock::time_point deadline;
  };

  void work(std::stop_token stop);
  void watch_deadlines(std::stop_token stop);
  void run(Job job);
  void request_stop(Running& r, StopReason reason);

  WorkerPoolOptions options_;
  JobStore& store_;
  ArtifactStore& artifacts_;
  EventLog& events_;
  MetricsRegistry& metrics_;
  JobRunner runner_;

  mutable std::mutex mutex_;  // guards running_ and pairs claims with their registration
  std::condition_variable_any wake_;
  std::map<std::string, std::shared_ptr<Running>> running_;
  std::atomic<bool> claiming_{true};
  std::atomic<std::uint64_t> pending_notifications_{0};
  std::vector<std::jthread> threads_;
  std::jthread watchdog_;
};

}  // namespace otquad::server
