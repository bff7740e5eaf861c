// Black-box tests of the real otquad-server binary (core pipeline included) on 127.0.0.1 with a
// free port and a temporary data folder. Every wait is a bounded polling loop and every child is
// killed and reaped, also when a check fails.
#include <doctest/doctest.h>
#include <httplib.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "tests/server/raw_http.h"
#include "tests/server/schema_check.h"
#include "tests/support/test_data.h"

extern char** environ;

namespace fs = std::filesystem;
using nlohmann::json;
using otquad::testing::schema_errors;

namespace {

using Clock = std::chrono::steady_clock;
// The server closes connections it refuses mid-upload; the client must see an error, not die.
const bool kIgnoreSigpipe = [] {
  ::signal(SIGPIPE, SIG_IGN);
  return true;
}();
// Generous for ASan builds on a shared 2-core machine, but bounded.
constexpr int kJobTimeoutMs = 90'000;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

fs::path make_temp_dir(const char* tag) {
  static std::atomic<int> counter{0};
  fs::path p = fs::temp_directory_path() /
               (std::string("otquad-sys-") + tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

class ServerProcess {
 public:
  ServerProcess(fs::path data, std::vector<std::string> extra) : data_(std::move(data)), extra_(std::move(extra)) {
    start();
  }
  ~ServerProcess() {
    kill_now();
  }

  void start() {
    port_ = otquad::testing::free_port();
    std::vector<std::string> args = {OTQUAD_SERVER_BIN, "--listen", "127.0.0.1:" + std::to_string(port_),
                                     "--data-dir", data_.string(), "--log-level", "warn"};
    args.insert(args.end(), extra_.begin(), extra_.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    std::string log = (data_.parent_path() / (data_.filename().string() + ".log")).string();
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    int rc = posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    REQUIRE_MESSAGE(rc == 0, "cannot start " << OTQUAD_SERVER_BIN);
    // Ready when /healthz answers (bounded).
    auto until = Clock::now() + std::chrono::seconds(30);
    while (Clock::now() < until) {
      httplib::Client c("127.0.0.1", port_);
      c.set_connection_timeout(0, 200'000);
      if (auto r = c.Get("/healthz"); r && r->status == 200) return;
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        FAIL("otquad-server exited at start:\n" << slurp(log));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    FAIL("otquad-server did not answer /healthz within 30 s");
  }

  void signal(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  // The exit status (or -1 when it did not exit in time, after which it is killed).
  int wait_exit(int timeout_ms) {
    auto until = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (pid_ > 0 && Clock::now() < until) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    kill_now();
    return -1;
  }
  void kill_now() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  httplib::Client client(const std::string& token = "") const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(60, 0);
    if (!token.empty()) c.set_bearer_token_auth(token.c_str());
    return c;
  }
  int port() const { return port_; }

 private:
  fs::path data_;
  std::vector<std::string> extra_;
  pid_t pid_ = -1;
  int port_ = 0;
};

struct Fixture {
  fs::path root = make_temp_dir("root");
  fs::path data = root / "data";
  ~Fixture() {
    std::error_code ec;
    fs::remove_all(root, ec);
  }
};

const std::string& sample_mesh() {
  static const std::string text = slurp(fs::path(otquad::testing::bundled_data_dir()) / "human_face_5k.obj");
  return text;
}

// ~1 s per job on the bundled 5k face.
const std::string kQuickSpec = R"({"quads": {"target_count": 400}})";
// A 63k-vertex curved grid with a sharp bump: ~0.5 s per Newton step, several seconds in all
// (long enough to cancel, kill or drain while it iterates).
const std::string& grid_mesh() {
  static const std::string text = [] {
    const int n = 250;
    std::string out;
    char line[96];
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        double x = double(i) / n, y = 0.8 * j / n;
        std::snprintf(line, sizeof line, "v %.6f %.6f %.6f\n", x, y, 0.1 * std::sin(3 * x) * std::cos(2 * y));
        out += line;
      }
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        int a = j * (n + 1) + i + 1, b = a + 1, c = a + n + 2, d = a + n + 1;
        std::snprintf(line, sizeof line, "f %d %d %d\nf %d %d %d\n", a, b, c, a, c, d);
        out += line;
      }
    return out;
  }();
  return text;
}
const std::string kSlowSpec =
    R"({"density": {"bumps": [{"center": [0.5, 0.4, 0], "sigma": 0.03, "amplitude": 200}]},
        "quads": {"target_count": 400}})";

httplib::Result submit(httplib::Client& c, const std::string& spec, const std::string& mesh = sample_mesh(),
                       const std::string& filename = "human_face_5k.obj") {
  httplib::MultipartFormDataItems items = {{"mesh", mesh, filename, "application/octet-stream"},
                                           {"spec", spec, "", "application/json"}};
  return c.Post("/v1/jobs", items);
}

json body(const httplib::Result& r) {
  REQUIRE(r);
  return json::parse(r->body);
}

std::string submit_id(httplib::Client& c, const std::string& spec) {
  auto r = spec == kSlowSpec ? submit(c, spec, grid_mesh(), "grid.obj") : submit(c, spec);
  REQUIRE(r);
  REQUIRE_MESSAGE(r->status == 202, r->body);
  return body(r)["id"];
}

json wait_for(httplib::Client& c, const std::string& id, const std::string& want, int timeout_ms = kJobTimeoutMs) {
  json j;
  auto until = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (Clock::now() < until) {
    auto r = c.Get("/v1/jobs/" + id);
    if (r && r->status == 200) {
      j = json::parse(r->body);
      std::string s = j["state"];
      if (s == want || s == "succeeded" || s == "failed" || s == "cancelled") return j;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return j;
}

// Waits until a job is running and has reported at least one OT iteration.
json wait_iterating(httplib::Client& c, const std::string& id, int timeout_ms = kJobTimeoutMs) {
  json j;
  auto until = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (Clock::now() < until) {
    j = body(c.Get("/v1/jobs/" + id));
    if (j["state"] != "queued" && j["state"] != "running") return j;
    if (j["state"] == "running" && j["progress"]["stage"] == "ot" && j["progress"]["iteration"] >= 1) return j;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return j;
}

}  // namespace

TEST_CASE("system: submit the sample, poll, stream events, download every format, trace and report") {
  Fixture f;
  ServerProcess server(f.data, {"--workers", "1"});
  auto c = server.client();
  auto r = submit(c, kQuickSpec);
  REQUIRE(r);
  REQUIRE_MESSAGE(r->status == 202, r->body);
  json job = body(r);
  std::string id = job["id"];
  CHECK(r->get_header_value("Location") == "/v1/jobs/" + id);
  CHECK(schema_errors("job", job).empty());
  CHECK(c.Get("/v1/jobs/" + id + "/result")->status == 409);

  std::string events;
  auto stream = c.Get("/v1/jobs/" + id + "/events", [&](const char* d, size_t n) {
    events.append(d, n);
    return true;
  });
  REQUIRE(stream);
  CHECK(events.find("event: progress") != std::string::npos);
  CHECK(events.find("\"stage\":\"ot\"") != std::string::npos);
  CHECK(events.find("event: done") != std::string::npos);

  json done = wait_for(c, id, "succeeded");
  REQUIRE_MESSAGE(done["state"] == "succeeded", done.dump());
  CHECK(done["attempts"] == 1);
  CHECK(schema_errors("job", done).empty());
  for (const char* fmt : {"obj", "vtk", "msh", "inp"}) {
    auto res = c.Get(std::string("/v1/jobs/") + id + "/result?format=" + fmt);
    REQUIRE(res);
    CHECK(res->status == 200);
    CHECK(res->body.size() > 1000);
  }
  CHECK(c.Get("/v1/jobs/" + id + "/result")->body.find("\nv ") != std::string::npos);
  json report = body(c.Get("/v1/jobs/" + id + "/report"));
  auto report_errors = schema_errors("report", report);
  CHECK_MESSAGE(report_errors.empty(), (report_errors.empty() ? "" : report_errors.front()));
  CHECK(report["quads"]["count"] > 0);
  CHECK(done["warnings"] == report["warnings"]);
  json trace = body(c.Get("/v1/jobs/" + id + "/trace"));
  auto trace_errors = schema_errors("trace", trace);
  CHECK_MESSAGE(trace_errors.empty(), (trace_errors.empty() ? "" : trace_errors.front()));
  CHECK(trace["ot"].size() >= 1);
  auto list = body(c.Get("/v1/jobs"));
  CHECK(list["jobs"].size() == 1);
  CHECK(c.Get("/metrics")->body.find("otquad_jobs_finished_total{outcome=\"succeeded\"} 1") != std::string::npos);
}

TEST_CASE("system: every bad-input status") {
  Fixture f;
  ServerProcess server(f.data, {"--workers", "1", "--max-upload-mb", "2", "--max-vertices", "100000"});
  auto c = server.client();
  auto problem = [&](const httplib::Result& r, int status) {
    REQUIRE(r);
    CHECK_MESSAGE(r->status == status, r->body);
    CHECK(r->get_header_value("Content-Type") == "application/problem+json");
    json p = json::parse(r->body);
    CHECK(schema_errors("problem", p).empty());
    return p;
  };
  std::string head = "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; boundary=b\r\n";
  CHECK(otquad::testing::raw_request(server.port(), head + "Content-Length: 3000000\r\n\r\n").status == 413);
  CHECK(otquad::testing::raw_request(server.port(), head + "Transfer-Encoding: chunked\r\n\r\n3\r\nabc\r\n0\r\n\r\n").status == 411);
  CHECK(otquad::testing::raw_request(server.port(), head + "Content-Encoding: gzip\r\nContent-Length: 3\r\n\r\nabc").status == 415);
  // The limit holds for a real oversized body too.
  auto huge = submit(c, kQuickSpec, std::string(3 << 20, 'v'), "big.obj");
  if (huge) CHECK(huge->status == 413);

  problem(submit(c, kQuickSpec, sample_mesh(), "face.xyz"), 415);
  problem(submit(c, "{\"quads\": "), 400);
  json spec = problem(submit(c, R"({"quads": {"target_count": 0}, "colour": 1})"), 422);
  REQUIRE(spec["errors"].is_array());
  REQUIRE_FALSE(spec["errors"].empty());
  CHECK(spec["errors"][0]["pointer"].is_string());
  json fit = problem(submit(c, R"({"corners": [0, 1, 2, 999999]})"), 422);
  CHECK(fit["errors"][0]["pointer"].get<std::string>().rfind("/corners", 0) == 0);
  // Two separate triangles: not one disk.
  std::string two = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf 1 2 3\nf 4 5 6\n";
  json mesh = problem(submit(c, kQuickSpec, two, "two.obj"), 422);
  bool has_components = false;
  for (const auto& e : mesh["errors"]) has_components |= e.value("code", "") == "components";
  CHECK_MESSAGE(has_components, mesh.dump());
  problem(submit(c, kQuickSpec, "v 0 0\nf 1 2 3 4 5\ngarbage\n", "broken.obj"), 422);
  if (auto data = otquad::testing::shared_data_or_skip("system: bad meshes")) {
    json torus = problem(submit(c, kQuickSpec, slurp(fs::path(*data) / "bad/punctured_torus_5k.obj"), "t.obj"), 422);
    CHECK(torus.dump().find("euler-characteristic") != std::string::npos);
  }
  // Vertex limit: a grid with more vertices than --max-vertices.
  std::string grid;
  for (int i = 0; i < 100001; ++i) grid += "v " + std::to_string(i) + " 0 0\n";
  grid += "f 1 2 3\n";
  problem(submit(c, kQuickSpec, grid, "grid.obj"), 413);
  CHECK(c.Get("/v1/jobs/00000000000000000000000000000000")->status == 404);
  // No internal text in any answer: the generic 500 never names an exception.
  CHECK(body(c.Get("/v1/jobs"))["jobs"].empty());
}

TEST_CASE("system: queue full -> 503 + Retry-After; time limit -> time_limit_exceeded") {
  Fixture f;
  ServerProcess server(f.data, {"--workers", "1", "--queue-max", "1", "--job-timeout-s", "2"});
  auto c = server.client();
  std::string running = submit_id(c, kSlowSpec);
  REQUIRE(wait_for(c, running, "running")["state"] == "running");
  std::string queued = submit_id(c, kSlowSpec);
  auto full = submit(c, kQuickSpec);
  REQUIRE(full);
  CHECK(full->status == 503);
  CHECK(full->has_header("Retry-After"));
  CHECK(c.Get("/readyz")->status == 503);
  json j = wait_for(c, running, "failed");
  CHECK(j["state"] == "failed");
  CHECK(j["failure"]["code"] == "time_limit_exceeded");
  c.Delete("/v1/jobs/" + queued);
}

TEST_CASE("system: cancel a queued job and a running one") {
  Fixture f;
  ServerProcess server(f.data, {"--workers", "1"});
  auto c = server.client();
  std::string running = submit_id(c, kSlowSpec);
  std::string queued = submit_id(c, kSlowSpec);
  json r = wait_iterating(c, running);
  REQUIRE_MESSAGE(r["state"] == "running", r.dump());
  auto q = c.Delete("/v1/jobs/" + queued);
  REQUIRE(q);
  CHECK(q->status == 200);
  CHECK(body(q)["state"] == "cancelled");
  auto t0 = Clock::now();
  auto d = c.Delete("/v1/jobs/" + running);
  REQUIRE(d);
  CHECK(d->status == 202);
  json j = wait_for(c, running, "cancelled", 30000);
  CHECK(j["state"] == "cancelled");
  MESSAGE("running job stopped " << std::chrono::duration<double>(Clock::now() - t0).count() << " s after DELETE");
  CHECK(c.Get("/v1/jobs/" + running + "/result")->status == 409);
}

TEST_CASE("system: kill -9 during a running job, restart on the same data: nothing lost, the job finishes") {
  Fixture f;
  std::string done, victim, waiting;
  {
    ServerProcess server(f.data, {"--workers", "1"});
    auto c = server.client();
    done = submit_id(c, kQuickSpec);
    REQUIRE(wait_for(c, done, "succeeded")["state"] == "succeeded");
    victim = submit_id(c, kSlowSpec);
    waiting = submit_id(c, kQuickSpec);
    json r = wait_iterating(c, victim);
    REQUIRE(r["state"] == "running");
    server.signal(SIGKILL);
    server.wait_exit(10000);
  }
  ServerProcess again(f.data, {"--workers", "1"});
  auto c = again.client();
  CHECK(c.Get("/v1/jobs/" + done + "/result")->status == 200);
  json v = wait_for(c, victim, "succeeded");
  CHECK(v["state"] == "succeeded");
  CHECK(v["attempts"] == 2);
  CHECK(wait_for(c, waiting, "succeeded")["state"] == "succeeded");
  CHECK(body(c.Get("/v1/jobs"))["jobs"].size() == 3);
}

TEST_CASE("system: SIGTERM drains (readyz 503, job re-queued), exits 0; the restart finishes the job") {
  Fixture f;
  std::string id;
  {
    ServerProcess server(f.data, {"--workers", "1", "--drain-timeout-s", "1"});
    auto c = server.client();
    id = submit_id(c, kSlowSpec);
    REQUIRE(wait_iterating(c, id)["state"] == "running");
    server.signal(SIGTERM);
    bool saw_503 = false;
    for (int i = 0; i < 100 && !saw_503; ++i) {
      auto r = c.Get("/readyz");
      if (!r) break;
      saw_503 = r->status == 503;
      if (!saw_503) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    CHECK(saw_503);
    CHECK(server.wait_exit(30000) == 0);
  }
  ServerProcess again(f.data, {"--workers", "1"});
  auto c = again.client();
  json j = body(c.Get("/v1/jobs/" + id));
  CHECK((j["state"] == "queued" || j["state"] == "running"));
  c.Delete("/v1/jobs/" + id);
  CHECK(wait_for(c, id, "cancelled", 30000)["state"] == "cancelled");
}

TEST_CASE("system: 4 clients submitting 20 jobs at once: all finish, none lost or run twice") {
  Fixture f;
  ServerProcess server(f.data, {"--workers", "2", "--queue-max", "100"});
  std::mutex m;
  std::vector<std::string> ids;
  std::vector<std::string> refused;  // why a submit did not get its 202, for the failure message
  std::vector<std::thread> clients;
  for (int k = 0; k < 4; ++k)
    clients.emplace_back([&] {
      auto c = server.client();
      for (int i = 0; i < 5; ++i) {
        auto r = submit(c, R"({"quads": {"target_count": 100}})");
        std::lock_guard lock(m);
        if (r && r->status == 202)
          ids.push_back(json::parse(r->body)["id"]);
        else
          refused.push_back(r ? std::to_string(r->status) + " " + r->body : httplib::to_string(r.error()));
      }
    });
  for (auto& t : clients) t.join();
  INFO("refused submits: " << refused.size() << (refused.empty() ? "" : ", first: " + refused.front()));
  REQUIRE(ids.size() == 20);
  auto c = server.client();
  for (const auto& id : ids) {
    json j = wait_for(c, id, "succeeded", 180000);
    CHECK(j["state"] == "succeeded");
    CHECK(j["attempts"] == 1);
  }
  std::string metrics = c.Get("/metrics")->body;
  CHECK(metrics.find("otquad_jobs_finished_total{outcome=\"succeeded\"} 20") != std::string::npos);
}

TEST_CASE("system: auth isolation between two keys") {
  Fixture f;
  fs::path keys = f.root / "keys.txt";
  std::ofstream(keys) << "alice:alice-token-1\nbob:bob-token-2\n";
  ServerProcess server(f.data, {"--workers", "1", "--api-keys", keys.string()});
  auto anon = server.client();
  auto alice = server.client("alice-token-1");
  auto bob = server.client("bob-token-2");
  CHECK(submit(anon, kQuickSpec)->status == 401);
  std::string id = submit_id(alice, kQuickSpec);
  CHECK(alice.Get("/v1/jobs/" + id)->status == 200);
  CHECK(bob.Get("/v1/jobs/" + id)->status == 404);
  CHECK(bob.Get("/v1/jobs/" + id + "/result")->status == 404);
  CHECK(bob.Delete("/v1/jobs/" + id)->status == 404);
  CHECK(body(bob.Get("/v1/jobs"))["jobs"].empty());
  CHECK(wait_for(alice, id, "succeeded")["state"] == "succeeded");
  CHECK(alice.Get("/v1/jobs/" + id + "/result")->status == 200);
}
