#pragma once
// Per-job event history for Server-Sent Events: state changes and (throttled) progress, each with
// an increasing id so a client resumes with Last-Event-ID. Held in memory; after a restart a job's
// history starts again from its stored state, with ids larger than any before (they start at the
// creation time in milliseconds).
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "server/job.h"

namespace otquad::server {

struct JobEvent {
  std::int64_t id = 0;
  std::string type;  // "state", "progress" or "done"
  std::string data;  // one line of JSON
};

class EventLog {
 public:
  // `progress_interval`: at most one progress event per job per interval (a stage change always
  // gets one). `max_events`: history kept per job (oldest progress events dropped first).
  explicit EventLog(std::chrono::milliseconds progress_interval, std::size_t max_events = 2000);

  // Records a state change; a terminal state is followed by a "done" event.
  void publish_state(const Job& job);
  // Records progress (always kept as the live value; turned into an event when due).
  void publish_progress(const std::string& job_id, const JobProgress& progress);
  std::optional<JobProgress> live_progress(const std::string& job_id) const;

  // Starts a history from the stored job when this process has none (after a restart).
  void ensure(const Job& job);
  // Events with id > after_id; waits up to `timeout` when there are none yet. Returns early (with
  // nothing) after close_all().
  std::vector<JobEvent> wait(const std::string& job_id, std::int64_t after_id,
                             std::chrono::milliseconds timeout);
  void forget(const std::string& job_id);
  void close_all();  // wakes every waiter (shutdown)
  bool closed() const;

 private:
  struct History {
    std::int64_t next_id = 0;
    std::deque<JobEvent> events;
    JobProgress live;
    bool has_live = false;
    std::string last_stage;
    std::chrono::steady_clock::time_point last_progress{};
  };
  History& history(const std::string& job_id);  // mutex held
  void append(History& h, std::string type, std::string data);

  std::chrono::milliseconds progress_interval_;
  std::size_t max_events_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, History> jobs_;
  bool closed_ = false;
};

}  // namespace otquad::server
