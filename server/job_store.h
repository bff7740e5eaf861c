#pragma once
// Durable job records. One interface so a PostgreSQL backend (several replicas, SKIP LOCKED
// claims) can replace the embedded SQLite one without touching the API or the workers.
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "server/job.h"

namespace otquad::server {

class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RecoveryCounts {
  int requeued = 0;     // were running, started again
  int worker_lost = 0;  // were running with the attempt limit used up
  int queued = 0;       // still waiting
};

class JobStore {
 public:
  virtual ~JobStore() = default;

  // All methods are thread-safe and throw StoreError when the store is unusable.
  virtual void insert(Job& job) = 0;  // sets job.seq; committed when it returns
  virtual std::optional<Job> get(const std::string& id) = 0;
  virtual std::optional<Job> find_by_idempotency_key(const std::string& owner, const std::string& key) = 0;
  // The oldest queued job, now running with attempts + 1 (atomic: no job is claimed twice).
  virtual std::optional<Job> claim_next(double now) = 0;
  // queued -> cancelled; false when the job was not queued.
  virtual bool cancel_if_queued(const std::string& id, double now) = 0;
  // running -> a terminal state with its failure and last progress.
  virtual void finish(const std::string& id, JobState state, const std::string& failure_code,
                      const std::string& failure_detail, const JobProgress& progress, double now) = 0;
  // running -> queued; `keep_attempt` false gives the attempt back (a drain is not a lost worker).
  virtual void requeue(const std::string& id, bool keep_attempt) = 0;
  // Start-up: running jobs re-queued, or failed with worker_lost once attempts >= max_attempts.
  virtual RecoveryCounts recover(int max_attempts, double now) = 0;
  // Newest first, seq < before_seq (0: from the newest); `owner` empty with `all_owners` lists all.
  virtual std::vector<Job> list(const std::string& owner, bool all_owners, std::int64_t before_seq,
                                int limit) = 0;
  virtual int count(JobState state) = 0;
  // Deletes finished jobs with finished_at < cutoff; returns their ids (to remove their folders).
  virtual std::vector<std::string> expire(double cutoff) = 0;
  virtual std::vector<std::string> all_ids() = 0;
  virtual bool healthy() = 0;
};

// SQLite in WAL mode at `path` (created with its schema when absent). synchronous=FULL: a
// committed job survives power loss, not only kill -9.
std::unique_ptr<JobStore> open_sqlite_job_store(const std::string& path);

}  // namespace otquad::server
