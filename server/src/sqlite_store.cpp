// The single-node store: SqlStore over SQLite (data_dir/jobs.sqlite, WAL, synchronous=FULL, one
// connection) and the blob directory (blob_store.cpp). One process uses the database, so a write
// transaction holds the whole of it, and notifications are delivered in process after the commit.
#include <sqlite3.h>

#include <chrono>
#include <deque>
#include <filesystem>
#include <mutex>

#include "sql_store.h"
#include "sigparam/wire/sha256.h"

namespace sigparam::server {
namespace {

namespace fs = std::filesystem;

struct StmtDeleter {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Stmt = std::unique_ptr<sqlite3_stmt, StmtDeleter>;

void nowMsFunction(sqlite3_context* ctx, int, sqlite3_value**) {
  sqlite3_result_int64(ctx, std::chrono::duration_cast<std::chrono::milliseconds>(
                                std::chrono::system_clock::now().time_since_epoch())
                                .count());
}

class SqliteDriver;

class SqliteTx final : public sql::Tx {
 public:
  SqliteTx(SqliteDriver& d, std::unique_lock<std::mutex> lock) : d_(d), lock_(std::move(lock)) {}
  ~SqliteTx() override;
  Result<sql::Rows> exec(std::string const& sql, std::vector<sql::Value> const& params) override;
  Status commit() override;
  void notify(std::string const& channel, std::string const& payload) override {
    pending_.emplace_back(channel, payload);
  }
  Status lock(std::string const&) override { return Status::ok(); }

 private:
  SqliteDriver& d_;
  std::unique_lock<std::mutex> lock_;
  bool done_ = false;
  std::vector<std::pair<std::string, std::string>> pending_;
};

class SqliteDriver final : public sql::Driver {
 public:
  SqliteDriver(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  ~SqliteDriver() override { sqlite3_close(db_); }

  std::string describe() const override { return "sqlite:" + path_; }

  Result<std::unique_ptr<sql::Tx>> begin(bool write) override {
    std::unique_lock lock(mu_);
    if (Status st = run(write ? "BEGIN IMMEDIATE" : "BEGIN"); !st) return st;
    return std::unique_ptr<sql::Tx>(new SqliteTx(*this, std::move(lock)));
  }
  char const* skipLocked() const override { return ""; }
  char const* forUpdate() const override { return ""; }
  void setNotifyHandler(NotifyFn fn) override { notify_ = std::move(fn); }
  void startNotifications() override {}
  void stopNotifications() override {}

  Status run(char const* sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) == SQLITE_OK) return Status::ok();
    std::string m = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    return internalError(std::string("sqlite ") + sql + ": " + m);
  }

  Result<sql::Rows> exec(std::string const& sql, std::vector<sql::Value> const& params) {
    sqlite3_stmt* raw = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &raw, nullptr) != SQLITE_OK)
      return internalError("sqlite: " + std::string(sqlite3_errmsg(db_)) + " in: " + sql.substr(0, 200));
    Stmt st(raw);
    for (size_t i = 0; i < params.size(); ++i) {
      std::string name = std::to_string(i + 1);
      name.insert(name.begin(), '$');
      int at = sqlite3_bind_parameter_index(raw, name.c_str());
      if (at == 0) continue;  // a parameter the statement does not use
      if (auto const* v = std::get_if<int64_t>(&params[i])) {
        sqlite3_bind_int64(raw, at, *v);
      } else {
        auto const& s = std::get<std::string>(params[i]);
        sqlite3_bind_text(raw, at, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
      }
    }
    sql::Rows rows;
    int rc;
    while ((rc = sqlite3_step(raw)) == SQLITE_ROW) {
      sql::Row row;
      int n = sqlite3_column_count(raw);
      for (int c = 0; c < n; ++c) {
        if (sqlite3_column_type(raw, c) == SQLITE_NULL) {
          row.cols.emplace_back();
          continue;
        }
        auto p = reinterpret_cast<char const*>(sqlite3_column_text(raw, c));
        row.cols.emplace_back(std::string(p, static_cast<size_t>(sqlite3_column_bytes(raw, c))));
      }
      rows.push_back(std::move(row));
    }
    if (rc != SQLITE_DONE)
      return internalError("sqlite: " + std::string(sqlite3_errmsg(db_)) + " in: " + sql.substr(0, 200));
    return rows;
  }

  void deliver(std::vector<std::pair<std::string, std::string>> const& pending) {
    if (!notify_) return;
    for (auto const& [ch, payload] : pending) notify_(ch, payload);
  }

  Status init() {
    sqlite3_busy_timeout(db_, 5000);
    if (Status st = run("PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL;"); !st) return st;
    if (sqlite3_create_function(db_, "sigparam_now_ms", 0, SQLITE_UTF8, nullptr, nowMsFunction, nullptr, nullptr) !=
        SQLITE_OK)
      return internalError("sqlite: cannot define sigparam_now_ms: " + std::string(sqlite3_errmsg(db_)));
    return Status::ok();
  }

 private:
  friend class SqliteTx;
  sqlite3* db_;
  std::string path_;
  std::mutex mu_;  // one transaction at a time on the one connection
  NotifyFn notify_;
};

SqliteTx::~SqliteTx() {
  if (!done_) (void)d_.run("ROLLBACK");
  lock_.unlock();
  if (done_) d_.deliver(pending_);
}

Result<sql::Rows> SqliteTx::exec(std::string const& sql, std::vector<sql::Value> const& params) {
  return d_.exec(sql, params);
}

Status SqliteTx::commit() {
  Status st = d_.run("COMMIT");
  if (st) done_ = true;
  return st;
}

// Version 1 is the one table of earlier servers, exactly as they created it (so their databases
// open unchanged); version 2 adds the queue's leases, the attempts, and the ownership of blobs.
std::vector<sql::Migration> sqliteMigrations(std::string const& data_dir) {
  std::vector<sql::Migration> m;
  m.push_back({1,
               {"CREATE TABLE IF NOT EXISTS jobs(seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE, "
                "client_id TEXT NOT NULL, request_id TEXT NOT NULL, state INTEGER NOT NULL, mesh_blob TEXT NOT NULL, "
                "mesh_name TEXT NOT NULL, signal_blob TEXT NOT NULL, signal_name TEXT NOT NULL, options TEXT NOT NULL, "
                "progress TEXT NOT NULL, attempt INTEGER NOT NULL, cancel_requested INTEGER NOT NULL, error_code "
                "TEXT NOT NULL, error_message TEXT NOT NULL, created_ms INTEGER NOT NULL, started_ms INTEGER NOT NULL, "
                "finished_ms INTEGER NOT NULL, artifacts TEXT NOT NULL)",
                "CREATE UNIQUE INDEX IF NOT EXISTS jobs_request ON jobs(client_id, request_id) WHERE request_id <> ''",
                "CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state)"},
               {}});
  m.push_back(
      {2,
       {"ALTER TABLE jobs ADD COLUMN version INTEGER NOT NULL DEFAULT 1",
        "ALTER TABLE jobs ADD COLUMN lease_owner TEXT NOT NULL DEFAULT ''",
        "ALTER TABLE jobs ADD COLUMN lease_expires_ms INTEGER NOT NULL DEFAULT 0",
        "ALTER TABLE jobs ADD COLUMN not_before_ms INTEGER NOT NULL DEFAULT 0",
        "CREATE INDEX jobs_owner ON jobs(client_id, seq)",
        "CREATE INDEX jobs_finished ON jobs(finished_ms) WHERE state >= 3",
        "CREATE TABLE attempts(job_id TEXT NOT NULL, attempt INTEGER NOT NULL, replica TEXT NOT NULL, started_ms "
        "INTEGER NOT NULL, ended_ms INTEGER NOT NULL, outcome TEXT NOT NULL, error_code TEXT NOT NULL, "
        "error_message TEXT NOT NULL, PRIMARY KEY(job_id, attempt))",
        "CREATE TABLE job_blobs(job_id TEXT NOT NULL, sha256 TEXT NOT NULL, PRIMARY KEY(job_id, sha256))",
        "CREATE INDEX job_blobs_sha ON job_blobs(sha256)",
        "CREATE TABLE blobs(sha256 TEXT PRIMARY KEY, size INTEGER NOT NULL, created_ms INTEGER NOT NULL)",
        "CREATE TABLE blob_owners(owner TEXT NOT NULL, sha256 TEXT NOT NULL, last_used_ms INTEGER NOT NULL, "
        "PRIMARY KEY(owner, sha256))",
        "CREATE INDEX blob_owners_sha ON blob_owners(sha256)",
        // What earlier servers stored: every job's blobs belong to its client.
        "INSERT OR IGNORE INTO job_blobs(job_id, sha256) SELECT id, mesh_blob FROM jobs WHERE mesh_blob <> ''",
        "INSERT OR IGNORE INTO job_blobs(job_id, sha256) SELECT id, signal_blob FROM jobs WHERE signal_blob <> ''",
        "INSERT OR IGNORE INTO job_blobs(job_id, sha256) SELECT j.id, json_extract(a.value, '$.blob_id') FROM jobs j, "
        "json_each(CASE WHEN json_valid(j.artifacts) THEN j.artifacts ELSE '[]' END) a",
        "INSERT OR IGNORE INTO blob_owners(owner, sha256, last_used_ms) SELECT j.client_id, jb.sha256, "
        "sigparam_now_ms() FROM job_blobs jb JOIN jobs j ON j.id = jb.job_id"},
       // ... and every blob file they left is indexed (held by no one when no job uses it, so the
       // collector removes it after the retention).
       [data_dir](sql::Tx& tx) -> Status {
         std::error_code ec;
         for (auto const& e : fs::recursive_directory_iterator(fs::path(data_dir) / "blobs", ec)) {
           std::string name = e.path().filename().string();
           if (!e.is_regular_file(ec) || !wire::isSha256Hex(name)) continue;
           auto r = tx.exec("INSERT OR IGNORE INTO blobs(sha256, size, created_ms) VALUES ($1, $2, sigparam_now_ms())",
                            {name, static_cast<int64_t>(e.file_size(ec))});
           if (!r) return r.status();
         }
         return Status::ok();
       }});
  return m;
}

}  // namespace

Result<std::shared_ptr<SqlStore>> openSqliteStore(std::string const& data_dir) {
  std::error_code ec;
  fs::create_directories(data_dir, ec);
  if (ec) return internalError("cannot create " + data_dir + ": " + ec.message());
  auto bytes = openDirectoryBytes(data_dir);
  if (!bytes) return bytes.status();
  std::string path = data_dir + "/jobs.sqlite";
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr) !=
      SQLITE_OK) {
    std::string m = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return internalError("cannot open " + path + ": " + m);
  }
  auto driver = std::make_unique<SqliteDriver>(db, path);
  if (Status st = driver->init(); !st) return st;
  auto store = std::make_shared<SqlStore>(std::move(driver), std::move(*bytes), sqliteMigrations(data_dir));
  if (Status st = store->open(); !st) return st;
  // One process uses this database: the leases of the previous one ended with it, so the reaper
  // re-queues (or fails, after the last attempt) its runs at once.
  if (Status st = store->expireAllLeases(); !st) return st;
  return store;
}

}  // namespace sigparam::server
