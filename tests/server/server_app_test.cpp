// The assembled service (App) in-process on 127.0.0.1 with a fake pipeline: a runner that
// "iterates" with sleeps and honours the stop token, and a checker that counts `v` lines. These
// cover the HTTP behaviour that does not depend on the geometry (limits, states, cancel,
// deadline, drain, auth, SSE, metrics); server_system_test runs the real binary with core.
#include <doctest/doctest.h>
#include <httplib.h>

#include <csignal>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include <spdlog/spdlog.h>

#include "server/app.h"
#include "server/artifacts.h"
#include "server/ids.h"
#include "tests/server/raw_http.h"
#include "tests/server/schema_check.h"

using namespace otquad::server;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const bool kIgnoreSigpipe = [] {
  ::signal(SIGPIPE, SIG_IGN);  // refused uploads close the connection under the client
  return true;
}();
std::mutex g_runs_mutex;
std::map<std::string, int> g_runs;  // job id -> times the runner started it

// Mesh text "iterations=N sleep_ms=M" steers the fake run.
RunSummary fake_runner(const Job& job, const fs::path& dir, const otquad::ProgressSink& progress,
                       std::stop_token stop) {
  {
    std::lock_guard lock(g_runs_mutex);
    ++g_runs[job.id];
  }
  std::string mesh = read_file(dir / job.mesh_file);
  int iterations = 5, sleep_ms = 20;
  std::sscanf(mesh.c_str(), "iterations=%d sleep_ms=%d", &iterations, &sleep_ms);
  progress({"conformal", 0, 0});
  for (int i = 1; i <= iterations; ++i) {
    otquad::throw_if_stopped(stop);
    progress({"ot", i, 1.0 / i});
    std::this_thread::sleep_for(std::chrono::milliseconds(sleep_ms));
  }
  for (const char* f : {"obj", "vtk", "msh", "inp"})
    write_file_atomic(dir / (std::string("result.") + f), std::string("fake ") + f + "\n");
  write_file_atomic(dir / "report.json", R"json({"num_quads": 4, "warnings": ["1 of 4 quads are folded (fake)"]})json");
  write_file_atomic(dir / "trace.json", R"({"ot": []})");
  return {iterations, 4};
}

Admission fake_checker(const std::string& mesh, const std::string& filename, const std::string& spec,
                       const AdmissionLimits& limits) {
  Admission a;
  if (filename.size() < 4 || filename.substr(filename.size() - 4) != ".obj") {
    a.error = ErrorCode::unsupported_mesh_format;
    a.detail = "not obj";
    return a;
  }
  a.stored_name = "mesh.obj";
  auto doc = json::parse(spec, nullptr, false);
  if (doc.is_discarded()) {
    a.error = ErrorCode::malformed_request;
    a.detail = "bad json";
    return a;
  }
  if (doc.contains("bad")) {
    a.error = ErrorCode::invalid_spec;
    a.extra = {{"errors", json::array({{{"pointer", "/bad"}, {"message", "unknown key"}}})}};
    return a;
  }
  std::istringstream in(mesh);
  std::string line;
  while (std::getline(in, line)) a.vertices += line.rfind("v ", 0) == 0;
  if (a.vertices > limits.max_vertices) a.error = ErrorCode::mesh_too_large;
  return a;
}

struct Service {
  fs::path dir;
  ServerConfig config;
  std::unique_ptr<App> app;
  std::thread thread;
  int port = 0;

  explicit Service(ServerConfig c = {}, fs::path data = {}) : config(std::move(c)) {
    dir = data.empty() ? fs::temp_directory_path() / ("otquad-app-" + random_id128().substr(0, 12)) : data;
    config.data_dir = dir.string();
    config.port = 0;
    if (config.workers == 0) config.workers = 2;
    config.sse_heartbeat_s = 1;
    spdlog::set_level(spdlog::level::warn);
    config.sse_progress_ms = 0;
    config.drain_timeout_s = std::min(config.drain_timeout_s, 5);
    start();
  }
  void start() {
    app = std::make_unique<App>(config, fake_runner, fake_checker);
    REQUIRE(app->bind());
    port = app->port();
    thread = std::thread([this] { app->run(); });
    httplib::Client c("127.0.0.1", port);
    for (int i = 0; i < 200 && !c.Get("/healthz"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  void stop() {
    if (!app) return;
    app->shutdown();
    thread.join();
    app.reset();
  }
  ~Service() {
    stop();
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  httplib::Client client(const std::string& token = "") const {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(10, 0);
    if (!token.empty()) c.set_bearer_token_auth(token.c_str());
    return c;
  }
};

httplib::Result submit(httplib::Client& c, const std::string& mesh, const std::string& spec = "{}",
                       const std::string& filename = "face.obj", httplib::Headers headers = {}) {
  httplib::MultipartFormDataItems items = {{"mesh", mesh, filename, "application/octet-stream"},
                                           {"spec", spec, "", "application/json"}};
  return c.Post("/v1/jobs", headers, items);
}

json body(const httplib::Result& r) { return json::parse(r->body); }

// Polls until the job's state is `want` or a terminal state; bounded.
json wait_state(httplib::Client& c, const std::string& id, const std::string& want, int timeout_ms = 20000) {
  json j;
  auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (std::chrono::steady_clock::now() < until) {
    auto r = c.Get("/v1/jobs/" + id);
    REQUIRE(r);
    j = body(r);
    std::string s = j["state"];
    if (s == want || s == "succeeded" || s == "failed" || s == "cancelled") return j;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return j;
}

const std::string kSmallMesh = "iterations=3 sleep_ms=10\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
const std::string kSlowMesh = "iterations=1000 sleep_ms=20\nv 0 0 0\n";

}  // namespace

TEST_CASE("app: submit, poll, result in each format, trace, report, list") {
  Service s;
  auto c = s.client();
  auto r = submit(c, kSmallMesh);
  REQUIRE(r);
  CHECK(r->status == 202);
  json job = body(r);
  std::string id = job["id"];
  CHECK(is_valid_job_id(id));
  CHECK(r->get_header_value("Location") == "/v1/jobs/" + id);
  CHECK(job["state"] == "queued");
  CHECK(job["input"]["vertices"] == 3);
  CHECK(otquad::testing::schema_errors("job", job).empty());

  auto early = c.Get("/v1/jobs/" + id + "/result");
  json done = wait_state(c, id, "succeeded");
  CHECK(done["state"] == "succeeded");
  CHECK(done["attempts"] == 1);
  CHECK(done["progress"]["stage"] == "ot");
  CHECK(done["progress"]["iteration"] == 3);
  CHECK(done["timings"]["running_s"].is_number());
  CHECK(otquad::testing::schema_errors("job", done).empty());
  CHECK(done["warnings"] == json::array({"1 of 4 quads are folded (fake)"}));  // the report's, in the job
  CHECK(job.find("warnings") == job.end());  // not before it succeeded
  for (const char* f : {"obj", "vtk", "msh", "inp"}) {
    auto res = c.Get("/v1/jobs/" + id + "/result?format=" + f);
    REQUIRE(res);
    CHECK(res->status == 200);
    CHECK(res->body == std::string("fake ") + f + "\n");
  }
  CHECK(c.Get("/v1/jobs/" + id + "/result?format=stl")->status == 400);
  CHECK(body(c.Get("/v1/jobs/" + id + "/report"))["num_quads"] == 4);
  CHECK(c.Get("/v1/jobs/" + id + "/trace")->status == 200);
  CHECK(c.Get("/v1/jobs/0123456789abcdef0123456789abcdef")->status == 404);
  CHECK(c.Get("/v1/jobs/../../etc/passwd")->status == 404);

  for (int i = 0; i < 4; ++i) REQUIRE(submit(c, kSmallMesh)->status == 202);
  auto page = body(c.Get("/v1/jobs?page_size=3"));
  CHECK(page["jobs"].size() == 3);
  REQUIRE(page["next_page_token"].is_string());
  auto page2 = body(c.Get("/v1/jobs?page_size=3&page_token=" + page["next_page_token"].get<std::string>()));
  CHECK(page2["jobs"].size() == 2);
  CHECK(page2["next_page_token"].is_null());
  CHECK(page2["jobs"][1]["id"] == id);
  CHECK(c.Get("/v1/jobs?page_size=0")->status == 400);
  (void)early;
}

TEST_CASE("app: a job that has not succeeded answers 409 for its artifacts") {
  Service s;
  auto c = s.client();
  std::string id = body(submit(c, kSlowMesh))["id"];
  auto r = c.Get("/v1/jobs/" + id + "/result");
  CHECK(r->status == 409);
  CHECK(r->get_header_value("Content-Type") == "application/problem+json");
  CHECK(c.Delete("/v1/jobs/" + id)->status >= 200);
}

TEST_CASE("app: cancel a queued job at once and a running one within an iteration") {
  ServerConfig cfg;
  cfg.workers = 1;
  Service s(cfg);
  auto c = s.client();
  std::string running = body(submit(c, kSlowMesh))["id"];
  std::string queued = body(submit(c, kSlowMesh))["id"];
  REQUIRE(wait_state(c, running, "running")["state"] == "running");
  auto rq = c.Delete("/v1/jobs/" + queued);
  CHECK(rq->status == 200);
  CHECK(body(rq)["state"] == "cancelled");
  auto t0 = std::chrono::steady_clock::now();
  auto rr = c.Delete("/v1/jobs/" + running);
  CHECK(rr->status == 202);
  json j = wait_state(c, running, "cancelled", 5000);
  CHECK(j["state"] == "cancelled");
  CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(3));
  std::lock_guard lock(g_runs_mutex);
  CHECK(g_runs[queued] == 0);
}

TEST_CASE("app: the per-job deadline fails the job with time_limit_exceeded") {
  ServerConfig cfg;
  cfg.job_timeout_s = 1;
  Service s(cfg);
  auto c = s.client();
  std::string id = body(submit(c, kSlowMesh))["id"];
  json j = wait_state(c, id, "failed", 10000);
  CHECK(j["state"] == "failed");
  CHECK(j["failure"]["code"] == "time_limit_exceeded");
  CHECK(otquad::testing::schema_errors("job", j).empty());
}

TEST_CASE("app: limits and bad input answer before or without running anything") {
  ServerConfig cfg;
  cfg.max_upload_mb = 1;
  cfg.max_vertices = 2;
  Service s(cfg);
  auto c = s.client();
  // Content-Length over the limit: 413 with the body never sent.
  auto big = otquad::testing::raw_request(s.port,
      "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; boundary=b\r\n"
      "Content-Length: 999999999\r\n\r\n");
  CHECK(big.status == 413);
  CHECK(big.head.find("application/problem+json") != std::string::npos);
  auto chunked = otquad::testing::raw_request(s.port,
      "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; boundary=b\r\n"
      "Transfer-Encoding: chunked\r\n\r\n5\r\nhello\r\n0\r\n\r\n");
  CHECK(chunked.status == 411);
  auto gz = otquad::testing::raw_request(s.port,
      "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; boundary=b\r\n"
      "Content-Encoding: gzip\r\nContent-Length: 4\r\n\r\nabcd");
  CHECK(gz.status == 415);
  auto nolength = otquad::testing::raw_request(s.port, "POST /v1/jobs HTTP/1.1\r\nHost: x\r\n\r\n");
  CHECK(nolength.status == 411);
  // A lying REMOTE_ADDR header changes nothing and the library's pseudo headers are ignored.
  auto lie = otquad::testing::raw_request(s.port, "GET /healthz HTTP/1.1\r\nHost: x\r\nREMOTE_ADDR: 10.0.0.1\r\nConnection: close\r\n\r\n");
  CHECK(lie.status == 200);

  CHECK(c.Post("/v1/jobs", "{}", "application/json")->status == 415);
  CHECK(submit(c, kSmallMesh, "{}", "face.xyz")->status == 415);
  auto malformed = submit(c, kSmallMesh, "{not json");
  CHECK(malformed->status == 400);
  auto invalid = submit(c, kSmallMesh, R"({"bad": 1})");
  CHECK(invalid->status == 422);
  CHECK(body(invalid)["errors"][0]["pointer"] == "/bad");
  for (const auto* r : {&malformed, &invalid})
    CHECK(otquad::testing::schema_errors("problem", body(*r)).empty());
  CHECK(otquad::testing::schema_errors("problem", json::parse(big.body)).empty());
  CHECK(submit(c, kSmallMesh + "v 2 2 2\n")->status == 413);  // 4 vertices > 2
  CHECK(submit(c, "iterations=1 sleep_ms=1\nv 0 0 0\n")->status == 202);
  CHECK(c.Get("/nowhere")->status == 404);
  CHECK(c.Put("/v1/jobs", "x", "text/plain")->status == 405);
}

TEST_CASE("app: a full queue answers 503 with Retry-After; readyz follows") {
  ServerConfig cfg;
  cfg.workers = 1;
  cfg.queue_max = 2;
  Service s(cfg);
  auto c = s.client();
  std::string first = body(submit(c, kSlowMesh))["id"];
  REQUIRE(wait_state(c, first, "running")["state"] == "running");
  CHECK(submit(c, kSlowMesh)->status == 202);
  CHECK(submit(c, kSlowMesh)->status == 202);
  auto full = submit(c, kSlowMesh);
  CHECK(full->status == 503);
  CHECK(full->has_header("Retry-After"));
  CHECK(c.Get("/readyz")->status == 503);
  CHECK(c.Get("/healthz")->status == 200);
}

TEST_CASE("app: Idempotency-Key replays the job; another payload is 422") {
  Service s;
  auto c = s.client();
  httplib::Headers h = {{"Idempotency-Key", "abc-1"}};
  auto a = submit(c, kSmallMesh, "{}", "face.obj", h);
  auto b = submit(c, kSmallMesh, "{}", "face.obj", h);
  REQUIRE(a->status == 202);
  REQUIRE(b->status == 202);
  CHECK(body(a)["id"] == body(b)["id"]);
  CHECK(submit(c, kSmallMesh, R"({"quads": {}})", "face.obj", h)->status == 422);
}

TEST_CASE("app: API keys: 401 without a key, jobs visible only to their owner") {
  fs::path keys = fs::temp_directory_path() / ("otquad-keys-" + random_id128().substr(0, 8));
  {
    std::ofstream(keys) << "alice:token-a\nbob:token-b\n";
  }
  ServerConfig cfg;
  cfg.api_keys_file = keys.string();
  Service s(cfg);
  auto anon = s.client();
  auto alice = s.client("token-a");
  auto bob = s.client("token-b");
  CHECK(submit(anon, kSmallMesh)->status == 401);
  CHECK(s.client("nope").Get("/v1/jobs")->status == 401);
  auto r = submit(alice, kSmallMesh);
  REQUIRE(r->status == 202);
  std::string id = body(r)["id"];
  CHECK(alice.Get("/v1/jobs/" + id)->status == 200);
  CHECK(bob.Get("/v1/jobs/" + id)->status == 404);
  CHECK(bob.Delete("/v1/jobs/" + id)->status == 404);
  CHECK(bob.Get("/v1/jobs/" + id + "/events")->status == 404);
  CHECK(body(bob.Get("/v1/jobs"))["jobs"].empty());
  CHECK(body(alice.Get("/v1/jobs"))["jobs"].size() == 1);
  CHECK(anon.Get("/healthz")->status == 200);
  fs::remove(keys);
}

TEST_CASE("app: SSE streams progress and state with ids, resumes, heartbeats, caps streams") {
  ServerConfig cfg;
  cfg.max_streams = 2;
  Service s(cfg);
  auto c = s.client();
  std::string id = body(submit(c, "iterations=20 sleep_ms=50\n"))["id"];
  std::string text;
  auto r = c.Get("/v1/jobs/" + id + "/events", [&](const char* data, size_t n) {
    text.append(data, n);
    return true;
  });
  REQUIRE(r);
  CHECK(r->status == 200);
  CHECK(text.find("event: progress") != std::string::npos);
  CHECK(text.find("event: state") != std::string::npos);
  CHECK(text.find("\"succeeded\"") != std::string::npos);
  CHECK(text.find("event: done") != std::string::npos);
  // Resume: only events after the given id come back.
  auto first_id = text.find("id: ");
  REQUIRE(first_id != std::string::npos);
  std::string id0 = text.substr(first_id + 4, text.find('\n', first_id) - first_id - 4);
  std::string resumed;
  c.Get("/v1/jobs/" + id + "/events", {{"Last-Event-ID", id0}}, [&](const char* data, size_t n) {
    resumed.append(data, n);
    return true;
  });
  CHECK(resumed.find("id: " + id0 + "\n") == std::string::npos);
  CHECK(resumed.find("event: done") != std::string::npos);

  // Heartbeats on a quiet stream; the cap; a client that goes away frees its slot.
  std::string slow = body(submit(c, "iterations=100 sleep_ms=1500\n"))["id"];  // quiet between steps
  std::atomic<bool> stop{false};
  std::atomic<int> heartbeats{0};
  auto listen = [&] {
    auto lc = s.client();
    lc.Get("/v1/jobs/" + slow + "/events", [&](const char* data, size_t n) {
      if (std::string(data, n).find(": keep-alive") != std::string::npos) ++heartbeats;
      return !stop.load();
    });
  };
  std::thread l1(listen), l2(listen);
  auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (heartbeats < 2 && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  CHECK(heartbeats >= 2);
  CHECK(c.Get("/v1/jobs/" + slow + "/events")->status == 429);
  stop = true;
  l1.join();
  l2.join();
  // The server notices at its next write (a heartbeat within a second).
  bool freed = false;
  for (int i = 0; i < 100 && !freed; ++i) {
    std::string m = c.Get("/metrics")->body;
    freed = m.find("otquad_sse_streams 0") != std::string::npos;
    if (!freed) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  CHECK(freed);
  c.Delete("/v1/jobs/" + slow);
}

TEST_CASE("app: metrics expose jobs, queue, HTTP requests by route and code") {
  Service s;
  auto c = s.client();
  std::string id = body(submit(c, kSmallMesh))["id"];
  wait_state(c, id, "succeeded");
  c.Get("/v1/jobs/ffffffffffffffffffffffffffffffff");
  auto m = c.Get("/metrics");
  REQUIRE(m->status == 200);
  CHECK(m->get_header_value("Content-Type").find("text/plain; version=0.0.4") == 0);
  for (const char* needle : {"otquad_jobs_submitted_total 1", "otquad_jobs_finished_total{outcome=\"succeeded\"} 1",
                             "otquad_jobs_queued 0", "otquad_jobs_running 0", "otquad_job_duration_seconds_count 1",
                             "otquad_ot_iterations_count 1",
                             "otquad_http_requests_total{route=\"/v1/jobs/{id}\",method=\"GET\",code=\"404\"} 1",
                             "otquad_resident_memory_bytes"})
    CHECK_MESSAGE(m->body.find(needle) != std::string::npos, needle);
  auto spec = c.Get("/v1/openapi.yaml");
  CHECK(spec->status == 200);
  CHECK(spec->body.find("openapi:") == 0);
}

TEST_CASE("app: CORS headers and preflight for a configured origin") {
  ServerConfig cfg;
  cfg.cors_origin = "https://app.example";
  Service s(cfg);
  auto c = s.client();
  auto pre = c.Options("/v1/jobs");
  REQUIRE(pre);
  CHECK(pre->status == 204);
  CHECK(pre->get_header_value("Access-Control-Allow-Origin") == "https://app.example");
  CHECK(pre->get_header_value("Access-Control-Allow-Headers").find("Idempotency-Key") != std::string::npos);
  auto r = submit(c, kSmallMesh);
  CHECK(r->get_header_value("Access-Control-Allow-Origin") == "https://app.example");
  CHECK(r->get_header_value("Access-Control-Expose-Headers").find("Location") != std::string::npos);
}

TEST_CASE("app: drain re-queues a running job; a restart on the same data runs it once more") {
  ServerConfig cfg;
  cfg.workers = 1;
  cfg.drain_timeout_s = 0;
  fs::path data = fs::temp_directory_path() / ("otquad-drain-" + random_id128().substr(0, 12));
  std::string running, queued, done;
  {
    Service s(cfg, data);
    auto c = s.client();
    done = body(submit(c, kSmallMesh))["id"];
    REQUIRE(wait_state(c, done, "succeeded")["state"] == "succeeded");
    running = body(submit(c, "iterations=100 sleep_ms=20\n"))["id"];
    queued = body(submit(c, kSmallMesh))["id"];
    REQUIRE(wait_state(c, running, "running")["state"] == "running");
    std::thread drain([&] { s.app->shutdown(); });
    // While draining: readyz and POST 503 (checked until the listener stops).
    bool saw_503 = false;
    for (int i = 0; i < 50 && !saw_503; ++i) {
      auto r = c.Get("/readyz");
      saw_503 = r && r->status == 503;
    }
    drain.join();
    s.thread.join();
    s.app.reset();
    CHECK(saw_503);
    s.dir = fs::path();  // keep the data for the restart
  }
  Service again(cfg, data);
  auto c = again.client();
  CHECK(wait_state(c, running, "succeeded")["state"] == "succeeded");
  CHECK(wait_state(c, queued, "succeeded")["state"] == "succeeded");
  json d = body(c.Get("/v1/jobs/" + done));
  CHECK(d["state"] == "succeeded");
  CHECK(c.Get("/v1/jobs/" + done + "/result")->status == 200);
  CHECK(body(c.Get("/v1/jobs/" + running))["attempts"] == 1);  // the drain gave the attempt back
}

TEST_CASE("app: 4 clients x 20 jobs: all finish, none lost, none run twice") {
  ServerConfig cfg;
  cfg.workers = 2;
  cfg.queue_max = 100;
  Service s(cfg);
  std::mutex m;
  std::vector<std::string> ids;
  std::vector<std::thread> clients;
  for (int k = 0; k < 4; ++k)
    clients.emplace_back([&] {
      auto c = s.client();
      for (int i = 0; i < 20; ++i) {
        auto r = submit(c, "iterations=2 sleep_ms=2\n");
        if (r && r->status == 202) {
          std::lock_guard lock(m);
          ids.push_back(json::parse(r->body)["id"]);
        }
      }
    });
  for (auto& t : clients) t.join();
  REQUIRE(ids.size() == 80);
  auto c = s.client();
  for (const auto& id : ids) {
    json j = wait_state(c, id, "succeeded", 60000);
    CHECK(j["state"] == "succeeded");
    CHECK(j["attempts"] == 1);
  }
  std::lock_guard lock(g_runs_mutex);
  for (const auto& id : ids) CHECK(g_runs[id] == 1);
}

TEST_CASE("app: retention removes finished jobs and their folders") {
  ServerConfig cfg;
  cfg.retention_s = 1;
  Service s(cfg);
  auto c = s.client();
  std::string id = body(submit(c, kSmallMesh))["id"];
  REQUIRE(wait_state(c, id, "succeeded")["state"] == "succeeded");
  fs::path folder = s.dir / "jobs" / id;
  CHECK(fs::exists(folder));
  int status = 200;
  for (int i = 0; i < 100 && status == 200; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    status = c.Get("/v1/jobs/" + id)->status;
  }
  CHECK(status == 404);
  // The row goes first (so no GET sees a job without files), the folder right after.
  for (int i = 0; i < 100 && fs::exists(folder); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  CHECK_FALSE(fs::exists(folder));
}
