#include "server/worker_pool.h"

#include <spdlog/spdlog.h>

#include "core/common/errors.h"

namespace otquad::server {
namespace {

const std::vector<double> kDurationBuckets = {0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300, 600, 1800};
const std::vector<double> kIterationBuckets = {1, 2, 5, 10, 20, 50, 100, 200, 500, 1000};

}  // namespace

WorkerPool::WorkerPool(WorkerPoolOptions options, JobStore& store, ArtifactStore& artifacts,
                       EventLog& events, MetricsRegistry& metrics, JobRunner runner)
    : options_(options), store_(store), artifacts_(artifacts), events_(events), metrics_(metrics),
      runner_(std::move(runner)) {
  metrics_.gauge("otquad_jobs_running", "Jobs being run by this process",
                 [this] { return static_cast<double>(running()); });
}

WorkerPool::~WorkerPool() { drain(std::chrono::milliseconds(0)); }

void WorkerPool::start() {
  for (int i = 0; i < options_.workers; ++i)
    threads_.emplace_back([this](std::stop_token stop) { work(stop); });
  watchdog_ = std::jthread([this](std::stop_token stop) { watch_deadlines(stop); });
}

void WorkerPool::notify() {
  pending_notifications_.fetch_add(1);
  wake_.notify_one();
}

int WorkerPool::running() const {
  std::lock_guard lock(mutex_);
  return static_cast<int>(running_.size());
}

void WorkerPool::request_stop(Running& r, StopReason reason) {
  StopReason expected = StopReason::none;
  r.reason.compare_exchange_strong(expected, reason);
  r.source.request_stop();
}

CancelResult WorkerPool::cancel(const std::string& id) {
  std::lock_guard lock(mutex_);
  if (store_.cancel_if_queued(id, unix_now())) {
    if (auto job = store_.get(id)) events_.publish_state(*job);
    metrics_.counter("otquad_jobs_finished_total", "Jobs finished, by outcome", {{"outcome", "cancelled"}}).inc();
    return CancelResult::cancelled;
  }
  auto it = running_.find(id);
  if (it == running_.end()) return CancelResult::not_active;
  request_stop(*it->second, StopReason::cancel);
  return CancelResult::stopping;
}

void WorkerPool::work(std::stop_token stop) {
  while (!stop.stop_requested()) {
    std::optional<Job> job;
    if (claiming_) {
      std::lock_guard lock(mutex_);
      try {
        job = store_.claim_next(unix_now());
      } catch (const std::exception& e) {
        spdlog::error("claiming a job failed: {}", e.what());
      }
      if (job) {
        auto r = std::make_shared<Running>();
        r->deadline = std::chrono::steady_clock::now() + options_.job_timeout;
        running_[job->id] = r;
      }
    }
    if (job) {
      run(std::move(*job));
      continue;
    }
    // Idle: sleep until notified (or poll again after a second, covering lost wake-ups).
    std::unique_lock lock(mutex_);
    std::uint64_t seen = pending_notifications_.load();
    wake_.wait_for(lock, stop, std::chrono::seconds(1),
                   [&] { return pending_notifications_.load() != seen; });
  }
}

void WorkerPool::watch_deadlines(std::stop_token stop) {
  std::mutex sleep_mutex;
  std::condition_variable_any sleeper;
  while (!stop.stop_requested()) {
    {
      std::lock_guard lock(mutex_);
      auto now = std::chrono::steady_clock::now();
      for (auto& [id, r] : running_)
        if (now >= r->deadline) request_stop(*r, StopReason::deadline);
    }
    std::unique_lock lock(sleep_mutex);
    sleeper.wait_for(lock, stop, std::chrono::milliseconds(50), [] { return false; });
  }
}

void WorkerPool::run(Job job) {
  std::shared_ptr<Running> r;
  {
    std::lock_guard lock(mutex_);
    r = running_.at(job.id);
  }
  events_.publish_state(job);
  spdlog::info("job {} started (attempt {})", job.id, job.attempts);
  auto started = std::chrono::steady_clock::now();
  JobProgress last;
  ProgressSink sink = [&](const ProgressEvent& e) {
    last = {e.stage, e.iteration, e.error};
    events_.publish_progress(job.id, last);
  };

  JobState state = JobState::succeeded;
  std::string code, detail;
  bool requeue = false;
  RunSummary summary;
  try {
    summary = runner_(job, artifacts_.job_dir(job.id), sink, r->source.get_token());
  } catch (const otquad::Cancelled&) {
    switch (r->reason.load()) {
      case StopReason::cancel: state = JobState::cancelled; break;
      case StopReason::deadline:
        state = JobState::failed;
        code = kFailureTimeLimit;
        detail = "the job ran longer than " + std::to_string(options_.job_timeout.count() / 1000) + " s";
        break;
      case StopReason::drain: requeue = true; break;
      case StopReason::none:
        state = JobState::failed;
        code = kFailureInternal;
        detail = "the job stopped unexpectedly";
        break;
    }
  } catch (const otquad::InputError& e) {
    state = JobState::failed;
    code = kFailureInput;
    detail = e.code() + ": " + e.what();
  } catch (const otquad::SolverError& e) {
    state = JobState::failed;
    code = kFailureSolver;
    detail = e.stage() + ": " + e.what();
  } catch (const std::exception& e) {
    spdlog::error("job {} failed with an internal error: {}", job.id, e.what());
    state = JobState::failed;
    code = kFailureInternal;
    detail = "internal error";
  }
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  try {
    if (requeue) {
      store_.requeue(job.id, /*keep_attempt=*/false);
      job.state = JobState::queued;
      job.attempts = std::max(0, job.attempts - 1);
      events_.publish_state(job);
      spdlog::info("job {} stopped by the drain and re-queued", job.id);
    } else {
      store_.finish(job.id, state, code, detail, last, unix_now());
      job.state = state;
      job.failure_code = code;
      job.failure_detail = detail;
      std::string outcome = to_string(state);
      if (state == JobState::failed) outcome = code;
      metrics_.counter("otquad_jobs_finished_total", "Jobs finished, by outcome", {{"outcome", outcome}}).inc();
      metrics_.histogram("otquad_job_duration_seconds", "Run time of finished jobs", kDurationBuckets).observe(seconds);
      if (state == JobState::succeeded)
        metrics_.histogram("otquad_ot_iterations", "Newton iterations of succeeded jobs", kIterationBuckets)
            .observe(summary.ot_iterations);
      spdlog::info("job {} {} in {:.2f} s{}{}", job.id, to_string(state), seconds, code.empty() ? "" : ": ", code);
      events_.publish_state(job);
    }
  } catch (const std::exception& e) {
    // The row stays `running`; the next start re-queues it.
    spdlog::error("recording the end of job {} failed: {}", job.id, e.what());
  }
  std::lock_guard lock(mutex_);
  running_.erase(job.id);
}

void WorkerPool::drain(std::chrono::milliseconds budget) {
  claiming_ = false;
  auto until = std::chrono::steady_clock::now() + budget;
  while (std::chrono::steady_clock::now() < until && running() > 0)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, r] : running_) request_stop(*r, StopReason::drain);
  }
  for (auto& t : threads_) t.request_stop();
  wake_.notify_all();
  threads_.clear();  // joins
  if (watchdog_.joinable()) {
    watchdog_.request_stop();
    watchdog_.join();
  }
}

}  // namespace otquad::server
