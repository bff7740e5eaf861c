#pragma once
// The job record as stored, and its JSON form (proto/schemas/job.schema.json).
#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace otquad::server {

enum class JobState { queued, running, succeeded, failed, cancelled };

const char* to_string(JobState state);
std::optional<JobState> job_state_from_string(const std::string& text);
inline bool is_terminal(JobState s) {
  return s == JobState::succeeded || s == JobState::failed || s == JobState::cancelled;
}

struct JobProgress {
  std::string stage;   // core stage name ("conformal", "ot", ...), empty before the first event
  int iteration = 0;   // Newton iteration within the stage
  double error = 0;    // the stage's current convergence measure
};

// Failure codes of a failed job (proto/schemas/job.schema.json lists them).
inline constexpr const char* kFailureTimeLimit = "time_limit_exceeded";
inline constexpr const char* kFailureWorkerLost = "worker_lost";
inline constexpr const char* kFailureSolver = "solver_failed";
inline constexpr const char* kFailureInput = "invalid_input";
inline constexpr const char* kFailureInternal = "internal_error";

struct Job {
  std::string id;      // random 128-bit, 32 hex digits
  std::string owner;   // API-key owner name; empty without authentication
  std::int64_t seq = 0;  // store order (pagination key)
  JobState state = JobState::queued;
  int attempts = 0;    // runs started (a restart during a run starts another)
  double created_at = 0, started_at = 0, finished_at = 0;  // Unix seconds; 0 = not yet
  std::string mesh_filename;  // as the client named it (display only)
  std::string mesh_file;      // stored file name inside the job folder ("mesh.obj", ...)
  int input_vertices = 0, input_faces = 0;
  std::string idempotency_key, payload_hash;
  std::string failure_code, failure_detail;
  JobProgress progress;       // last known (live progress comes from the event log)
};

double unix_now();
std::string rfc3339(double unix_seconds);

// The API representation; `live` overrides the stored progress while the job runs.
nlohmann::json job_json(const Job& job, const std::optional<JobProgress>& live = std::nullopt);

}  // namespace otquad::server
