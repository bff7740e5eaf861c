// Unit tests of the service's parts: configuration, problem table, metrics, ids, auth, job store,
// artifacts, event log.
#include <doctest/doctest.h>

#include <filesystem>
#include <map>
#include <set>
#include <thread>

#include "server/artifacts.h"
#include "server/auth.h"
#include "server/config.h"
#include "server/event_log.h"
#include "server/ids.h"
#include "server/job_store.h"
#include "server/metrics.h"
#include "server/problem.h"

using namespace otquad::server;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("otquad-unit-" + random_id128().substr(0, 12));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

ConfigResult parse(std::vector<std::string> args, std::map<std::string, std::string> env = {}) {
  return parse_config(args, [env](const std::string& name) -> std::optional<std::string> {
    auto it = env.find(name);
    return it == env.end() ? std::nullopt : std::optional<std::string>(it->second);
  });
}

Job make_job(const std::string& owner = "") {
  Job j;
  j.id = random_id128();
  j.owner = owner;
  j.created_at = unix_now();
  j.mesh_filename = "face.obj";
  j.mesh_file = "mesh.obj";
  j.input_vertices = 10;
  j.input_faces = 12;
  return j;
}

}  // namespace

TEST_CASE("config: defaults, flags, environment, flag wins, errors") {
  auto d = parse({});
  REQUIRE(d.config);
  CHECK(d.config->host == "127.0.0.1");
  CHECK(d.config->port == 8080);
  CHECK(d.config->data_dir == "./otquad-data");
  CHECK(d.config->effective_workers() >= 1);

  auto f = parse({"--listen", "0.0.0.0:9000", "--workers=3", "--max-upload-mb", "5", "--cors-origin", "*"},
                 {{"OTQUAD_MAX_UPLOAD_MB", "7"}, {"OTQUAD_JOB_TIMEOUT_S", "12"}});
  REQUIRE(f.config);
  CHECK(f.config->host == "0.0.0.0");
  CHECK(f.config->port == 9000);
  CHECK(f.config->workers == 3);
  CHECK(f.config->max_upload_mb == 5);  // flag over environment
  CHECK(f.config->job_timeout_s == 12);  // environment alone
  CHECK(f.config->max_upload_bytes() == 5u << 20);
  CHECK(f.config->cors_origin == "*");

  CHECK(parse({"--workers", "-1"}).exit_code == 2);
  CHECK(parse({"--listen", "nohost"}).exit_code == 2);
  CHECK(parse({"--bogus", "1"}).exit_code == 2);
  CHECK(parse({}, {{"OTQUAD_WORKERS", "x"}}).exit_code == 2);
  auto help = parse({"--help"});
  CHECK_FALSE(help.config);
  CHECK(help.exit_code == 0);
  for (const char* name : {"--listen", "--data-dir", "--workers", "--max-upload-mb", "--max-vertices",
                           "--job-timeout-s", "--api-keys", "--cors-origin"})
    CHECK(help.message.find(name) != std::string::npos);
}

TEST_CASE("problem: every code has a problem+json answer with type, title, status") {
  for (ErrorCode c : {ErrorCode::malformed_request, ErrorCode::unauthorized, ErrorCode::not_found,
                      ErrorCode::not_finished, ErrorCode::length_required, ErrorCode::payload_too_large,
                      ErrorCode::mesh_too_large, ErrorCode::unsupported_encoding,
                      ErrorCode::unsupported_mesh_format, ErrorCode::invalid_spec, ErrorCode::invalid_mesh,
                      ErrorCode::queue_full, ErrorCode::draining, ErrorCode::internal}) {
    HttpResponse r = problem_response(c, "detail text");
    CHECK(r.content_type == "application/problem+json");
    auto j = nlohmann::json::parse(r.body);
    CHECK(j["status"] == r.status);
    CHECK(j["type"].get<std::string>().rfind(std::string(kProblemTypeBase), 0) == 0);
    CHECK(j["detail"] == "detail text");
    if (r.status == 503) CHECK(r.header("Retry-After"));
  }
  CHECK(problem_info(ErrorCode::length_required).status == 411);
  CHECK(problem_info(ErrorCode::unsupported_encoding).status == 415);
  CHECK(problem_info(ErrorCode::invalid_spec).status == 422);
}

TEST_CASE("metrics: counters, gauges, histograms in Prometheus text") {
  MetricsRegistry m;
  m.counter("x_total", "things", {{"route", "/a"}}).inc(2);
  m.counter("x_total", "things", {{"route", "/a"}}).inc();
  m.gauge("g", "a gauge", [] { return 4.5; });
  auto& h = m.histogram("d_seconds", "durations", {0.1, 1});
  h.observe(0.05);
  h.observe(0.5);
  h.observe(5);
  std::string text = m.render();
  CHECK(text.find("# TYPE x_total counter") != std::string::npos);
  CHECK(text.find("x_total{route=\"/a\"} 3") != std::string::npos);
  CHECK(text.find("g 4.5") != std::string::npos);
  CHECK(text.find("d_seconds_bucket{le=\"0.10000000000000001\"} 1") != std::string::npos);
  CHECK(text.find("d_seconds_bucket{le=\"+Inf\"} 3") != std::string::npos);
  CHECK(text.find("d_seconds_count 3") != std::string::npos);
  CHECK(resident_memory_bytes() > 0);
}

TEST_CASE("ids: 128-bit hex, distinct; only ids become paths") {
  std::set<std::string> ids;
  for (int i = 0; i < 1000; ++i) {
    std::string id = random_id128();
    CHECK(is_valid_job_id(id));
    ids.insert(id);
  }
  CHECK(ids.size() == 1000);
  CHECK_FALSE(is_valid_job_id("../../etc/passwd"));
  CHECK_FALSE(is_valid_job_id("ABCDEF0123456789abcdef0123456789"));
  TempDir dir;
  ArtifactStore artifacts(dir.path);
  CHECK_THROWS_AS(artifacts.job_dir("../x"), std::invalid_argument);
}

TEST_CASE("auth: bearer tokens map to owners; anything else is refused") {
  ApiKeys keys = ApiKeys::from_text("# comment\nalice:secret-a\n\nsecret-b\n");
  CHECK(keys.enabled());
  CHECK(keys.owner_for(std::string("Bearer secret-a")) == std::optional<std::string>("alice"));
  auto b = keys.owner_for(std::string("Bearer secret-b"));
  REQUIRE(b);
  CHECK(b->rfind("key-", 0) == 0);
  CHECK_FALSE(keys.owner_for(std::string("Bearer secret-c")));
  CHECK_FALSE(keys.owner_for(std::string("secret-a")));
  CHECK_FALSE(keys.owner_for(std::nullopt));
  CHECK(ApiKeys().owner_for(std::nullopt) == std::optional<std::string>(""));
}

TEST_CASE("job store: claim order, no double claim, cancel, recovery with attempts, pagination, expiry") {
  TempDir dir;
  auto store = open_sqlite_job_store((dir.path / "jobs.sqlite").string());
  std::vector<Job> jobs;
  for (int i = 0; i < 5; ++i) {
    jobs.push_back(make_job(i % 2 ? "bob" : "alice"));
    store->insert(jobs.back());
    CHECK(jobs.back().seq > 0);
  }
  CHECK(store->count(JobState::queued) == 5);
  auto first = store->claim_next(unix_now());
  REQUIRE(first);
  CHECK(first->id == jobs[0].id);
  CHECK(first->state == JobState::running);
  CHECK(first->attempts == 1);
  CHECK(store->cancel_if_queued(jobs[1].id, unix_now()));
  CHECK_FALSE(store->cancel_if_queued(jobs[0].id, unix_now()));  // running

  // Concurrent claims never hand out a job twice.
  std::mutex m;
  std::vector<std::string> claimed;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&] {
      while (auto j = store->claim_next(unix_now())) {
        std::lock_guard lock(m);
        claimed.push_back(j->id);
      }
    });
  for (auto& t : threads) t.join();
  CHECK(claimed.size() == 3);
  CHECK(std::set<std::string>(claimed.begin(), claimed.end()).size() == 3);

  store->finish(jobs[2].id, JobState::succeeded, "", "", {"quads", 0, 0}, unix_now());
  // Restart: running jobs go back to the queue, then fail after the attempt limit.
  RecoveryCounts r1 = store->recover(2, unix_now());
  CHECK(r1.requeued == 3);  // jobs 0, 3, 4
  CHECK(r1.worker_lost == 0);
  for (int i = 0; i < 3; ++i) REQUIRE(store->claim_next(unix_now()));
  RecoveryCounts r2 = store->recover(2, unix_now());
  CHECK(r2.worker_lost == 3);
  auto lost = store->get(jobs[0].id);
  REQUIRE(lost);
  CHECK(lost->state == JobState::failed);
  CHECK(lost->failure_code == "worker_lost");
  CHECK(lost->attempts == 2);
  CHECK(store->get(jobs[2].id)->state == JobState::succeeded);

  auto page1 = store->list("alice", false, 0, 2);
  REQUIRE(page1.size() == 2);
  CHECK(page1[0].id == jobs[4].id);
  CHECK(page1[1].id == jobs[2].id);
  auto page2 = store->list("alice", false, page1[1].seq, 2);
  REQUIRE(page2.size() == 1);
  CHECK(page2[0].id == jobs[0].id);
  CHECK(store->list("", true, 0, 10).size() == 5);

  auto expired = store->expire(unix_now() + 1);
  CHECK(expired.size() == 5);
  CHECK_FALSE(store->get(jobs[0].id));
  CHECK(store->healthy());
}

TEST_CASE("job store: a drain re-queue gives the attempt back") {
  TempDir dir;
  auto store = open_sqlite_job_store((dir.path / "jobs.sqlite").string());
  Job j = make_job();
  store->insert(j);
  REQUIRE(store->claim_next(unix_now()));
  store->requeue(j.id, false);
  auto back = store->get(j.id);
  CHECK(back->state == JobState::queued);
  CHECK(back->attempts == 0);
  auto again = store->find_by_idempotency_key("", "");
  CHECK(again);  // empty keys match empty keys only
}

TEST_CASE("artifacts: job folders appear complete; sweep removes orphans") {
  TempDir dir;
  ArtifactStore artifacts(dir.path);
  std::string id = random_id128(), orphan = random_id128();
  artifacts.create_job_dir(id, {{"mesh.obj", "v 0 0 0\n"}, {"spec.json", "{}"}});
  artifacts.create_job_dir(orphan, {{"mesh.obj", "x"}});
  CHECK(read_file(artifacts.job_dir(id) / "mesh.obj") == "v 0 0 0\n");
  write_file_atomic(artifacts.job_dir(id) / "report.json", "{\"a\":1}");
  CHECK(read_file(artifacts.job_dir(id) / "report.json") == "{\"a\":1}");
  fs::create_directories(dir.path / "tmp" / "leftover");
  CHECK(artifacts.sweep({id}) == 2);
  CHECK(fs::exists(artifacts.job_dir(id)));
  CHECK_FALSE(fs::exists(artifacts.job_dir(orphan)));
  CHECK(fs::is_empty(dir.path / "tmp"));
  for (const auto& e : fs::directory_iterator(artifacts.job_dir(id)))
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
  CHECK(artifacts.usable());
}

TEST_CASE("event log: increasing ids, throttled progress, resume after an id, done after terminal") {
  EventLog log(std::chrono::milliseconds(1000));
  Job j = make_job();
  log.publish_state(j);
  for (int i = 1; i <= 50; ++i) log.publish_progress(j.id, {"ot", i, 1.0 / i});
  log.publish_progress(j.id, {"quads", 0, 0});
  auto all = log.wait(j.id, 0, std::chrono::milliseconds(0));
  REQUIRE(all.size() == 3);  // state, first ot progress, stage change to quads
  CHECK(all[0].type == "state");
  CHECK(all[1].type == "progress");
  CHECK(all[2].data.find("quads") != std::string::npos);
  for (std::size_t i = 1; i < all.size(); ++i) CHECK(all[i].id > all[i - 1].id);
  CHECK(log.live_progress(j.id)->stage == "quads");
  auto after = log.wait(j.id, all[1].id, std::chrono::milliseconds(0));
  CHECK(after.size() == 1);

  std::thread later([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    j.state = JobState::succeeded;
    log.publish_state(j);
  });
  auto woke = log.wait(j.id, all[2].id, std::chrono::milliseconds(5000));
  later.join();
  REQUIRE_FALSE(woke.empty());
  auto rest = log.wait(j.id, all[2].id, std::chrono::milliseconds(0));
  REQUIRE(rest.size() == 2);
  CHECK(rest.back().type == "done");
}
