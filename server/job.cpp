#include "server/job.h"

#include <chrono>
#include <cmath>
#include <ctime>

namespace otquad::server {

const char* to_string(JobState state) {
  switch (state) {
    case JobState::queued: return "queued";
    case JobState::running: return "running";
    case JobState::succeeded: return "succeeded";
    case JobState::failed: return "failed";
    case JobState::cancelled: return "cancelled";
  }
  return "queued";
}

std::optional<JobState> job_state_from_string(const std::string& text) {
  for (JobState s : {JobState::queued, JobState::running, JobState::succeeded, JobState::failed,
                     JobState::cancelled})
    if (text == to_string(s)) return s;
  return std::nullopt;
}

double unix_now() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

std::string rfc3339(double unix_seconds) {
  auto whole = static_cast<std::time_t>(std::floor(unix_seconds));
  int millis = static_cast<int>((unix_seconds - static_cast<double>(whole)) * 1000.0);
  std::tm tm{};
  gmtime_r(&whole, &tm);
  char buf[40];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[48];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, millis);
  return out;
}

nlohmann::json job_json(const Job& job, const std::optional<JobProgress>& live) {
  using nlohmann::json;
  const JobProgress& p = live ? *live : job.progress;
  std::string base = "/v1/jobs/" + job.id;
  json j = {
      {"id", job.id},
      {"state", to_string(job.state)},
      {"attempts", job.attempts},
      {"created_at", rfc3339(job.created_at)},
      {"started_at", job.started_at > 0 ? json(rfc3339(job.started_at)) : json(nullptr)},
      {"finished_at", job.finished_at > 0 ? json(rfc3339(job.finished_at)) : json(nullptr)},
      {"input", {{"filename", job.mesh_filename}, {"vertices", job.input_vertices}, {"faces", job.input_faces}}},
      {"progress", {{"stage", p.stage.empty() ? json(nullptr) : json(p.stage)},
                    {"iteration", p.iteration},
                    {"error", std::isfinite(p.error) ? json(p.error) : json(nullptr)}}},
      {"failure", nullptr},
      {"links", {{"self", base}, {"events", base + "/events"}, {"result", base + "/result"},
                 {"trace", base + "/trace"}, {"report", base + "/report"}}},
  };
  double now = unix_now();
  json timings = json::object();
  double queued_until = job.started_at > 0 ? job.started_at : (job.finished_at > 0 ? job.finished_at : now);
  timings["queued_s"] = std::max(0.0, queued_until - job.created_at);
  if (job.started_at > 0)
    timings["running_s"] = std::max(0.0, (job.finished_at > 0 ? job.finished_at : now) - job.started_at);
  else
    timings["running_s"] = nullptr;
  j["timings"] = timings;
  if (job.state == JobState::failed)
    j["failure"] = {{"code", job.failure_code}, {"detail", job.failure_detail}};
  return j;
}

}  // namespace otquad::server
