#include "server/event_log.h"

#include <cmath>

#include <nlohmann/json.hpp>

namespace otquad::server {

EventLog::EventLog(std::chrono::milliseconds progress_interval, std::size_t max_events)
    : progress_interval_(progress_interval), max_events_(max_events) {}

EventLog::History& EventLog::history(const std::string& job_id) {
  auto [it, inserted] = jobs_.try_emplace(job_id);
  if (inserted) it->second.next_id = static_cast<std::int64_t>(unix_now() * 1000.0);
  return it->second;
}

void EventLog::append(History& h, std::string type, std::string data) {
  h.events.push_back({++h.next_id, std::move(type), std::move(data)});
  if (h.events.size() > max_events_) {
    for (auto it = h.events.begin(); it != h.events.end(); ++it) {
      if (it->type == "progress") {
        h.events.erase(it);
        break;
      }
    }
    if (h.events.size() > max_events_) h.events.pop_front();
  }
}

static std::string state_data(const Job& job) {
  nlohmann::json j = {{"id", job.id}, {"state", to_string(job.state)}, {"attempts", job.attempts}};
  if (job.state == JobState::failed) j["failure"] = {{"code", job.failure_code}, {"detail", job.failure_detail}};
  return j.dump();
}

void EventLog::publish_state(const Job& job) {
  {
    std::lock_guard lock(mutex_);
    History& h = history(job.id);
    append(h, "state", state_data(job));
    if (is_terminal(job.state)) append(h, "done", nlohmann::json{{"state", to_string(job.state)}}.dump());
  }
  changed_.notify_all();
}

void EventLog::publish_progress(const std::string& job_id, const JobProgress& progress) {
  bool appended = false;
  {
    std::lock_guard lock(mutex_);
    History& h = history(job_id);
    h.live = progress;
    h.has_live = true;
    auto now = std::chrono::steady_clock::now();
    if (progress.stage != h.last_stage || now - h.last_progress >= progress_interval_) {
      h.last_stage = progress.stage;
      h.last_progress = now;
      nlohmann::json j = {{"stage", progress.stage}, {"iteration", progress.iteration},
                          {"error", std::isfinite(progress.error) ? nlohmann::json(progress.error) : nlohmann::json(nullptr)}};
      append(h, "progress", j.dump());
      appended = true;
    }
  }
  if (appended) changed_.notify_all();
}

std::optional<JobProgress> EventLog::live_progress(const std::string& job_id) const {
  std::lock_guard lock(mutex_);
  auto it = jobs_.find(job_id);
  if (it == jobs_.end() || !it->second.has_live) return std::nullopt;
  return it->second.live;
}

void EventLog::ensure(const Job& job) {
  std::lock_guard lock(mutex_);
  if (jobs_.count(job.id)) return;
  History& h = history(job.id);
  append(h, "state", state_data(job));
  if (is_terminal(job.state)) append(h, "done", nlohmann::json{{"state", to_string(job.state)}}.dump());
}

std::vector<JobEvent> EventLog::wait(const std::string& job_id, std::int64_t after_id,
                                     std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  auto collect = [&] {
    std::vector<JobEvent> out;
    auto it = jobs_.find(job_id);
    if (it == jobs_.end()) return out;
    for (const auto& e : it->second.events)
      if (e.id > after_id) out.push_back(e);
    return out;
  };
  std::vector<JobEvent> out = collect();
  if (!out.empty() || closed_) return out;
  changed_.wait_for(lock, timeout, [&] {
    if (closed_) return true;
    out = collect();
    return !out.empty();
  });
  return out;
}

void EventLog::forget(const std::string& job_id) {
  std::lock_guard lock(mutex_);
  jobs_.erase(job_id);
}

void EventLog::close_all() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  changed_.notify_all();
}

bool EventLog::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

}  // namespace otquad::server
