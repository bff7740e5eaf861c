#include <sqlite3.h>

#include <mutex>

#include "server/job_store.h"

namespace otquad::server {
namespace {

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS jobs (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  owner TEXT NOT NULL,
  state TEXT NOT NULL,
  attempts INTEGER NOT NULL DEFAULT 0,
  created_at REAL NOT NULL,
  started_at REAL NOT NULL DEFAULT 0,
  finished_at REAL NOT NULL DEFAULT 0,
  mesh_filename TEXT NOT NULL,
  mesh_file TEXT NOT NULL,
  input_vertices INTEGER NOT NULL,
  input_faces INTEGER NOT NULL,
  idempotency_key TEXT NOT NULL,
  payload_hash TEXT NOT NULL,
  failure_code TEXT NOT NULL DEFAULT '',
  failure_detail TEXT NOT NULL DEFAULT '',
  stage TEXT NOT NULL DEFAULT '',
  iteration INTEGER NOT NULL DEFAULT 0,
  error REAL NOT NULL DEFAULT 0
);
CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state, seq);
CREATE INDEX IF NOT EXISTS jobs_owner ON jobs(owner, seq);
CREATE INDEX IF NOT EXISTS jobs_idem ON jobs(owner, idempotency_key) WHERE idempotency_key != '';
)sql";

constexpr const char* kColumns =
    "seq, id, owner, state, attempts, created_at, started_at, finished_at, mesh_filename, mesh_file, "
    "input_vertices, input_faces, idempotency_key, payload_hash, failure_code, failure_detail, stage, "
    "iteration, error";

class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK)
      throw StoreError(std::string("sqlite prepare: ") + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& bind(int i, double v) { sqlite3_bind_double(stmt_, i, v); return *this; }
  Statement& bind(int i, std::int64_t v) { sqlite3_bind_int64(stmt_, i, v); return *this; }
  Statement& bind(int i, int v) { sqlite3_bind_int(stmt_, i, v); return *this; }

  bool step() {  // true: a row is available
    int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw StoreError(std::string("sqlite step: ") + sqlite3_errmsg(db_));
  }
  std::string text(int col) const {
    auto p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col))) : std::string();
  }
  std::int64_t int64(int col) const { return sqlite3_column_int64(stmt_, col); }
  double real(int col) const { return sqlite3_column_double(stmt_, col); }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

Job read_job(const Statement& s) {
  Job j;
  j.seq = s.int64(0);
  j.id = s.text(1);
  j.owner = s.text(2);
  j.state = job_state_from_string(s.text(3)).value_or(JobState::failed);
  j.attempts = static_cast<int>(s.int64(4));
  j.created_at = s.real(5);
  j.started_at = s.real(6);
  j.finished_at = s.real(7);
  j.mesh_filename = s.text(8);
  j.mesh_file = s.text(9);
  j.input_vertices = static_cast<int>(s.int64(10));
  j.input_faces = static_cast<int>(s.int64(11));
  j.idempotency_key = s.text(12);
  j.payload_hash = s.text(13);
  j.failure_code = s.text(14);
  j.failure_detail = s.text(15);
  j.progress.stage = s.text(16);
  j.progress.iteration = static_cast<int>(s.int64(17));
  j.progress.error = s.real(18);
  return j;
}

class SqliteJobStore final : public JobStore {
 public:
  explicit SqliteJobStore(const std::string& path) {
    if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                        nullptr) != SQLITE_OK) {
      std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close(db_);
      throw StoreError("cannot open job store " + path + ": " + msg);
    }
    sqlite3_busy_timeout(db_, 5000);
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=FULL");
    exec("PRAGMA foreign_keys=ON");
    exec(kSchema);
  }
  ~SqliteJobStore() override { sqlite3_close(db_); }

  void insert(Job& job) override {
    std::lock_guard lock(mutex_);
    Statement s(db_, std::string("INSERT INTO jobs (id, owner, state, attempts, created_at, mesh_filename, "
                                 "mesh_file, input_vertices, input_faces, idempotency_key, payload_hash) "
                                 "VALUES (?,?,?,?,?,?,?,?,?,?,?) RETURNING seq"));
    s.bind(1, job.id).bind(2, job.owner).bind(3, std::string(to_string(job.state))).bind(4, job.attempts)
        .bind(5, job.created_at).bind(6, job.mesh_filename).bind(7, job.mesh_file)
        .bind(8, job.input_vertices).bind(9, job.input_faces).bind(10, job.idempotency_key)
        .bind(11, job.payload_hash);
    if (!s.step()) throw StoreError("insert returned no row");
    job.seq = s.int64(0);
    while (s.step()) {
    }
  }

  std::optional<Job> get(const std::string& id) override {
    std::lock_guard lock(mutex_);
    Statement s(db_, std::string("SELECT ") + kColumns + " FROM jobs WHERE id = ?");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return read_job(s);
  }

  std::optional<Job> find_by_idempotency_key(const std::string& owner, const std::string& key) override {
    std::lock_guard lock(mutex_);
    Statement s(db_, std::string("SELECT ") + kColumns +
                         " FROM jobs WHERE owner = ? AND idempotency_key = ? ORDER BY seq DESC LIMIT 1");
    s.bind(1, owner).bind(2, key);
    if (!s.step()) return std::nullopt;
    return read_job(s);
  }

  std::optional<Job> claim_next(double now) override {
    std::lock_guard lock(mutex_);
    Statement s(db_, std::string("UPDATE jobs SET state = 'running', attempts = attempts + 1, started_at = ? "
                                 "WHERE seq = (SELECT seq FROM jobs WHERE state = 'queued' ORDER BY seq LIMIT 1) "
                                 "RETURNING ") + kColumns);
    s.bind(1, now);
    if (!s.step()) return std::nullopt;
    Job job = read_job(s);
    while (s.step()) {
    }
    return job;
  }

  bool cancel_if_queued(const std::string& id, double now) override {
    std::lock_guard lock(mutex_);
    Statement s(db_, "UPDATE jobs SET state = 'cancelled', finished_at = ? WHERE id = ? AND state = 'queued'");
    s.bind(1, now).bind(2, id);
    s.step();
    return sqlite3_changes(db_) == 1;
  }

  void finish(const std::string& id, JobState state, const std::string& failure_code,
              const std::string& failure_detail, const JobProgress& progress, double now) override {
    std::lock_guard lock(mutex_);
    Statement s(db_, "UPDATE jobs SET state = ?, failure_code = ?, failure_detail = ?, stage = ?, "
                     "iteration = ?, error = ?, finished_at = ? WHERE id = ?");
    s.bind(1, std::string(to_string(state))).bind(2, failure_code).bind(3, failure_detail)
        .bind(4, progress.stage).bind(5, progress.iteration).bind(6, progress.error).bind(7, now).bind(8, id);
    s.step();
  }

  void requeue(const std::string& id, bool keep_attempt) override {
    std::lock_guard lock(mutex_);
    Statement s(db_, keep_attempt
                         ? "UPDATE jobs SET state = 'queued', started_at = 0 WHERE id = ? AND state = 'running'"
                         : "UPDATE jobs SET state = 'queued', started_at = 0, attempts = MAX(0, attempts - 1) "
                           "WHERE id = ? AND state = 'running'");
    s.bind(1, id);
    s.step();
  }

  RecoveryCounts recover(int max_attempts, double now) override {
    std::lock_guard lock(mutex_);
    RecoveryCounts counts;
    exec("BEGIN IMMEDIATE");
    try {
      {
        Statement s(db_, "UPDATE jobs SET state = 'failed', failure_code = 'worker_lost', "
                         "failure_detail = 'the server stopped during the job too often', finished_at = ? "
                         "WHERE state = 'running' AND attempts >= ?");
        s.bind(1, now).bind(2, max_attempts);
        s.step();
        counts.worker_lost = sqlite3_changes(db_);
      }
      {
        Statement s(db_, "UPDATE jobs SET state = 'queued', started_at = 0 WHERE state = 'running'");
        s.step();
        counts.requeued = sqlite3_changes(db_);
      }
      exec("COMMIT");
    } catch (...) {
      exec("ROLLBACK");
      throw;
    }
    Statement c(db_, "SELECT COUNT(*) FROM jobs WHERE state = 'queued'");
    if (c.step()) counts.queued = static_cast<int>(c.int64(0));
    return counts;
  }

  std::vector<Job> list(const std::string& owner, bool all_owners, std::int64_t before_seq, int limit) override {
    std::lock_guard lock(mutex_);
    std::string sql = std::string("SELECT ") + kColumns + " FROM jobs WHERE seq < ?" +
                      (all_owners ? "" : " AND owner = ?") + " ORDER BY seq DESC LIMIT ?";
    Statement s(db_, sql);
    int i = 1;
    s.bind(i++, before_seq > 0 ? before_seq : std::numeric_limits<std::int64_t>::max());
    if (!all_owners) s.bind(i++, owner);
    s.bind(i++, limit);
    std::vector<Job> out;
    while (s.step()) out.push_back(read_job(s));
    return out;
  }

  int count(JobState state) override {
    std::lock_guard lock(mutex_);
    Statement s(db_, "SELECT COUNT(*) FROM jobs WHERE state = ?");
    s.bind(1, std::string(to_string(state)));
    return s.step() ? static_cast<int>(s.int64(0)) : 0;
  }

  std::vector<std::string> expire(double cutoff) override {
    std::lock_guard lock(mutex_);
    Statement s(db_, "DELETE FROM jobs WHERE state IN ('succeeded','failed','cancelled') AND finished_at > 0 "
                     "AND finished_at < ? RETURNING id");
    s.bind(1, cutoff);
    std::vector<std::string> ids;
    while (s.step()) ids.push_back(s.text(0));
    return ids;
  }

  std::vector<std::string> all_ids() override {
    std::lock_guard lock(mutex_);
    Statement s(db_, "SELECT id FROM jobs");
    std::vector<std::string> ids;
    while (s.step()) ids.push_back(s.text(0));
    return ids;
  }

  bool healthy() override {
    try {
      std::lock_guard lock(mutex_);
      Statement s(db_, "SELECT 1");
      return s.step();
    } catch (const StoreError&) {
      return false;
    }
  }

 private:
  void exec(const char* sql) {
    char* error = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &error) != SQLITE_OK) {
      std::string msg = error ? error : "unknown";
      sqlite3_free(error);
      throw StoreError(std::string("sqlite: ") + msg);
    }
  }

  std::mutex mutex_;  // one connection, serialised: claims are atomic within the process
  sqlite3* db_ = nullptr;
};

}  // namespace

std::unique_ptr<JobStore> open_sqlite_job_store(const std::string& path) {
  return std::make_unique<SqliteJobStore>(path);
}

}  // namespace otquad::server
