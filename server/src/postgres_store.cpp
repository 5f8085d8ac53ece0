// The farm's store: SqlStore over PostgreSQL (libpqxx) for the records, and the blob bytes in the
// same database as chunks of at most 1 MiB (table chunks: key = the sha256 of a published blob, or
// "u:<owner key>:<sha256>" for an upload in progress, "p:<random>" for an artifact being stored).
// A pool of connections serves the store's calls, each for one short transaction; one more
// connection LISTENs to the store's notifications and reconnects on its own.
#include <pqxx/pqxx>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <random>
#include <thread>

#include "sql_store.h"
#include "sigparam/wire/sha256.h"

namespace sigparam::server {
namespace {

constexpr uint64_t kChunk = 1 << 20;

// A lost or unreachable database (and anything the database says about its own availability) is
// UNAVAILABLE; every other failure INTERNAL.
Status pgError(std::string const& what, std::exception const& e) {
  std::string m = e.what();
  while (!m.empty() && (m.back() == '\n' || m.back() == ' ')) m.pop_back();
  if (dynamic_cast<pqxx::broken_connection const*>(&e) || dynamic_cast<pqxx::in_doubt_error const*>(&e))
    return Status(StatusCode::kUnavailable, "PostgreSQL unavailable (" + what + "): " + m);
  if (auto const* s = dynamic_cast<pqxx::sql_error const*>(&e)) {
    std::string state = s->sqlstate();
    if (state.rfind("08", 0) == 0 || state.rfind("57P", 0) == 0 || state == "53300")
      return Status(StatusCode::kUnavailable, "PostgreSQL unavailable (" + what + "): " + m);
    if (state == "23505") return Status(StatusCode::kFailedPrecondition, "PostgreSQL (" + what + "): " + m);
  }
  return internalError("PostgreSQL (" + what + "): " + m);
}

// postgres://user:secret@host/db -> postgres://user@host/db (for logs and describe()).
std::string withoutPassword(std::string const& url) {
  auto scheme = url.find("://");
  auto at = url.find('@');
  if (scheme == std::string::npos || at == std::string::npos) return url;
  auto colon = url.find(':', scheme + 3);
  if (colon == std::string::npos || colon > at) return url;
  return url.substr(0, colon) + url.substr(at);
}

// The connection URL with the client settings the store relies on: a bounded connect, and TCP
// keepalives plus a user timeout so that a database that vanished is noticed within seconds.
std::string connectionString(PostgresOptions const& o) {
  std::string url = o.url;
  char sep = url.find('?') == std::string::npos ? '?' : '&';
  int timeout = std::max(1, static_cast<int>(std::lround(o.connect_timeout_seconds)));
  url += sep;
  url += "connect_timeout=" + std::to_string(timeout) + "&keepalives=1&keepalives_idle=5&keepalives_interval=2"
         "&keepalives_count=3&tcp_user_timeout=" + std::to_string(timeout * 3000) + "&application_name=sigparam-server";
  return url;
}

class PgPool {
 public:
  PgPool(std::string conninfo, int size) : conninfo_(std::move(conninfo)), size_(std::max(1, size)) {}

  // A connection of the pool (a new one when none is idle and the pool is not full), waiting up to
  // 10 s for one to be returned. UNAVAILABLE when the database cannot be reached.
  Result<std::unique_ptr<pqxx::connection>> acquire() {
    {
      std::unique_lock lock(mu_);
      if (!cv_.wait_for(lock, std::chrono::seconds(10), [this] { return !idle_.empty() || open_ < size_; }))
        return Status(StatusCode::kUnavailable, "PostgreSQL: all " + std::to_string(size_) +
                                                    " connections of the pool are busy (--store-pool-size)");
      if (!idle_.empty()) {
        auto c = std::move(idle_.back());
        idle_.pop_back();
        return c;
      }
      ++open_;
    }
    try {
      return std::make_unique<pqxx::connection>(conninfo_);
    } catch (std::exception const& e) {
      giveBack(nullptr);
      return pgError("connect", e);
    }
  }
  // Returns a connection (nullptr or a broken one: it is closed and its slot freed).
  void giveBack(std::unique_ptr<pqxx::connection> c) {
    std::lock_guard lock(mu_);
    if (c && c->is_open()) idle_.push_back(std::move(c));
    else --open_;
    cv_.notify_one();
  }
  // Closes the idle connections (after an error: the others may be dead too).
  void dropIdle() {
    std::lock_guard lock(mu_);
    open_ -= static_cast<int>(idle_.size());
    idle_.clear();
    cv_.notify_all();
  }
  std::string const& conninfo() const { return conninfo_; }

 private:
  std::string conninfo_;
  int size_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::unique_ptr<pqxx::connection>> idle_;
  int open_ = 0;
};

// A connection held for one transaction.
class PgConn {
 public:
  explicit PgConn(PgPool& pool) : pool_(pool) {}
  ~PgConn() {
    if (!conn_) return;
    if (broken_) conn_.reset();
    pool_.giveBack(std::move(conn_));
    if (broken_) pool_.dropIdle();
  }
  Status acquire() {
    auto c = pool_.acquire();
    if (!c) return c.status();
    conn_ = std::move(*c);
    return Status::ok();
  }
  pqxx::connection& get() { return *conn_; }
  // Maps an exception; a connection that failed is not reused.
  Status fail(std::string const& what, std::exception const& e) {
    Status st = pgError(what, e);
    if (st.code() == StatusCode::kUnavailable) broken_ = true;
    return st;
  }

 private:
  PgPool& pool_;
  std::unique_ptr<pqxx::connection> conn_;
  bool broken_ = false;
};

std::string shortSql(std::string const& sql) { return sql.substr(0, 80); }

class PgTx final : public sql::Tx {
 public:
  explicit PgTx(PgPool& pool) : conn_(pool) {}
  Status open() {
    if (Status st = conn_.acquire(); !st) return st;
    try {
      work_ = std::make_unique<pqxx::work>(conn_.get());
    } catch (std::exception const& e) {
      return conn_.fail("begin", e);
    }
    return Status::ok();
  }
  ~PgTx() override {
    try {
      work_.reset();  // aborts unless committed
    } catch (...) {
    }
  }
  Result<sql::Rows> exec(std::string const& sql, std::vector<sql::Value> const& params) override {
    std::vector<std::string> text;
    text.reserve(params.size());
    for (auto const& v : params)
      text.push_back(std::holds_alternative<int64_t>(v) ? std::to_string(std::get<int64_t>(v)) : std::get<std::string>(v));
    try {
      pqxx::result r = work_->exec_params(sql, pqxx::prepare::make_dynamic_params(text));
      sql::Rows rows;
      rows.reserve(r.size());
      for (auto const& row : r) {
        sql::Row out;
        out.cols.reserve(row.size());
        for (auto const& f : row)
          out.cols.push_back(f.is_null() ? std::optional<std::string>() : std::optional<std::string>(f.c_str()));
        rows.push_back(std::move(out));
      }
      return rows;
    } catch (std::exception const& e) {
      return conn_.fail(shortSql(sql), e);
    }
  }
  Status commit() override {
    try {
      work_->commit();
    } catch (std::exception const& e) {
      return conn_.fail("commit", e);
    }
    return Status::ok();
  }
  void notify(std::string const& channel, std::string const& payload) override {
    (void)exec("SELECT pg_notify($1, $2)", {channel, payload});
  }
  Status lock(std::string const& key) override {
    auto r = exec("SELECT pg_advisory_xact_lock(hashtextextended($1, 0))", {key});
    return r ? Status::ok() : r.status();
  }
  pqxx::work& work() { return *work_; }
  Status fail(std::string const& what, std::exception const& e) { return conn_.fail(what, e); }

 private:
  PgConn conn_;
  std::unique_ptr<pqxx::work> work_;
};

class PostgresDriver final : public sql::Driver {
 public:
  explicit PostgresDriver(PostgresOptions const& o)
      : pool_(connectionString(o), o.pool_size), describe_(withoutPassword(o.url)) {}
  ~PostgresDriver() override { stopNotifications(); }

  std::string describe() const override { return describe_; }
  Result<std::unique_ptr<sql::Tx>> begin(bool) override {
    auto tx = beginPg();
    if (!tx) return tx.status();
    return std::unique_ptr<sql::Tx>(std::move(*tx));
  }
  Result<std::unique_ptr<PgTx>> beginPg() {
    auto tx = std::make_unique<PgTx>(pool_);
    if (Status st = tx->open(); !st) return st;
    return tx;
  }
  char const* skipLocked() const override { return " FOR UPDATE SKIP LOCKED"; }
  char const* forUpdate() const override { return " FOR UPDATE"; }
  void setNotifyHandler(NotifyFn fn) override { notify_ = std::move(fn); }

  void startNotifications() override {
    std::lock_guard lock(listen_mu_);
    if (listener_.joinable()) return;
    stop_ = false;
    listener_ = std::thread([this] { listenLoop(); });
  }
  void stopNotifications() override {
    {
      std::lock_guard lock(listen_mu_);
      stop_ = true;
    }
    if (listener_.joinable()) listener_.join();
  }

 private:
  struct Receiver final : pqxx::notification_receiver {
    Receiver(pqxx::connection_base& c, std::string const& channel, NotifyFn const& fn)
        : pqxx::notification_receiver(c, channel), fn_(fn) {}
    void operator()(std::string const& payload, int) override {
      if (fn_) fn_(channel(), payload);
    }
    NotifyFn const& fn_;
  };

  // LISTENs on one connection of its own; after a reconnect tells the handler that notifications
  // may have been missed.
  void listenLoop() {
    bool first = true;
    while (!stop_) {
      try {
        pqxx::connection c(pool_.conninfo());
        Receiver jobs(c, "sigparam_jobs", notify_), queue(c, "sigparam_queue", notify_);
        c.get_notifs();  // executes the LISTENs
        if (!first && notify_) notify_("", "");
        first = false;
        while (!stop_) c.await_notification(0, 200'000);
      } catch (std::exception const&) {
        for (int i = 0; i < 10 && !stop_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
  }

  friend class PostgresBytes;
  PgPool pool_;
  std::string describe_;
  NotifyFn notify_;
  std::mutex listen_mu_;
  std::atomic<bool> stop_{false};
  std::thread listener_;
};

std::string randomHex() {
  static std::mutex mu;
  static std::mt19937_64 rng(std::random_device{}());
  std::lock_guard lock(mu);
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(rng()));
  return buf;
}

class PostgresBytes final : public BlobBytes {
 public:
  explicit PostgresBytes(PostgresDriver& db) : db_(db) {}

  std::string describe() const override { return db_.describe() + " (table chunks)"; }

  Result<std::string> read(std::string const& sha, uint64_t offset, uint64_t max_bytes) override {
    auto tx = db_.beginPg();
    if (!tx) return tx.status();
    uint64_t end = max_bytes > UINT64_MAX - offset ? UINT64_MAX : offset + max_bytes;
    int64_t end_sql = end > static_cast<uint64_t>(INT64_MAX) ? INT64_MAX : static_cast<int64_t>(end);
    std::string out;
    try {
      auto r = (*tx)->work().exec_params(
          "SELECT off, data FROM chunks WHERE key = $1 AND off < $3 AND off + len > $2 ORDER BY off", sha,
          static_cast<long long>(offset), static_cast<long long>(end_sql));
      if (r.empty()) {
        auto total = (*tx)->work().exec_params("SELECT SUM(len) FROM chunks WHERE key = $1", sha);
        if (total[0][0].is_null()) return notFound("blob " + sha + " not found");
        uint64_t size = total[0][0].as<uint64_t>();
        if (offset > size)
          return invalidArgument("offset: " + std::to_string(offset) + " is past the end (" + std::to_string(size) +
                                 " bytes)");
        return out;
      }
      for (auto const& row : r) {
        uint64_t off = row[0].as<uint64_t>();
        pqxx::binarystring data(row[1]);
        uint64_t from = offset > off ? offset - off : 0;
        uint64_t to = std::min<uint64_t>(data.size(), end - off);
        out.append(reinterpret_cast<char const*>(data.data()) + from, to - from);
      }
    } catch (std::exception const& e) {
      return (*tx)->fail("read blob", e);
    }
    return out;
  }

  class PgStaging final : public Staging {
   public:
    PgStaging(PostgresBytes& b, std::string key, std::string sha, uint64_t received, bool resumable)
        : b_(b), key_(std::move(key)), sha_(std::move(sha)), received_(received), resumable_(resumable) {}
    ~PgStaging() override {
      if (!resumable_ && !published_) b_.drop(key_);
    }
    Status append(std::string const& data) override {
      for (uint64_t at = 0; at < data.size(); at += kChunk) {
        std::string piece = data.substr(at, kChunk);
        auto tx = b_.db_.beginPg();
        if (!tx) return tx.status();
        try {
          // Only at the end of what is staged: a concurrent stream of the same upload that moved
          // it makes this one fail (re-ask QueryUpload).
          auto r = (*tx)->work().exec_params(
              "INSERT INTO chunks(key, off, len, data, created_ms) SELECT $1, $2, $3, $4, sigparam_now_ms() "
              "WHERE (SELECT COALESCE(SUM(len), 0) FROM chunks WHERE key = $1) = $2",
              key_, static_cast<long long>(received_), static_cast<long long>(piece.size()),
              pqxx::binarystring(piece.data(), piece.size()));
          if (r.affected_rows() != 1) return moved();
          (*tx)->work().commit();
        } catch (std::exception const& e) {
          Status st = (*tx)->fail("upload chunk", e);
          return st.code() == StatusCode::kFailedPrecondition ? moved() : st;
        }
        received_ += piece.size();
      }
      return Status::ok();
    }
    uint64_t received() const override { return received_; }
    Status verify() override {
      auto tx = b_.db_.beginPg();
      if (!tx) return tx.status();
      std::string hash;
      try {
        // The database hashes the bytes where they are.
        auto r = (*tx)->work().exec_params(
            "SELECT encode(sha256(string_agg(data, ''::bytea ORDER BY off)), 'hex') FROM chunks WHERE key = $1", key_);
        hash = r[0][0].is_null() ? wire::sha256Hex("") : r[0][0].c_str();
      } catch (std::exception const& e) {
        return (*tx)->fail("hash upload", e);
      }
      if (hash != sha_) {
        b_.drop(key_);
        return invalidArgument("header.sha256: the received bytes hash to " + hash + ", not " + sha_);
      }
      return Status::ok();
    }
    Status publish(sql::Tx& tx) override {
      auto have = tx.exec("SELECT 1 FROM chunks WHERE key = $1 LIMIT 1", {sha_});
      if (!have) return have.status();
      auto r = have->empty() ? tx.exec("UPDATE chunks SET key = $2 WHERE key = $1", {key_, sha_})
                             : tx.exec("DELETE FROM chunks WHERE key = $1", {key_});
      if (!r) return r.status();
      published_ = true;
      return Status::ok();
    }

   private:
    Status moved() const {
      return Status(StatusCode::kFailedPrecondition,
                    "header.offset: another stream of this upload moved it past " + std::to_string(received_) +
                        " bytes (ask QueryUpload)");
    }
    PostgresBytes& b_;
    std::string key_, sha_;
    uint64_t received_;
    bool resumable_;
    bool published_ = false;
  };

  Result<uint64_t> staged(std::string const& owner_key, std::string const& sha) override {
    return stagedBytes(uploadKey(owner_key, sha));
  }

  Result<std::unique_ptr<Staging>> stage(std::string const& owner_key, std::string const& sha,
                                         uint64_t offset) override {
    std::string key = uploadKey(owner_key, sha);
    auto held = stagedBytes(key);
    if (!held) return held.status();
    if (offset > *held)
      return Status(StatusCode::kFailedPrecondition,
                    "header.offset: " + std::to_string(offset) + " but the server holds " + std::to_string(*held) +
                        " bytes of this upload (ask QueryUpload)");
    if (offset < *held) {  // resuming at a smaller offset drops the tail
      auto tx = db_.beginPg();
      if (!tx) return tx.status();
      try {
        auto& w = (*tx)->work();
        auto o = static_cast<long long>(offset);
        w.exec_params("DELETE FROM chunks WHERE key = $1 AND off >= $2", key, o);
        w.exec_params("UPDATE chunks SET data = substring(data FROM 1 FOR CAST($2 - off AS INTEGER)), len = $2 - off "
                      "WHERE key = $1 AND off < $2 AND off + len > $2",
                      key, o);
        w.commit();
      } catch (std::exception const& e) {
        return (*tx)->fail("truncate upload", e);
      }
    }
    return std::unique_ptr<Staging>(new PgStaging(*this, key, sha, offset, true));
  }

  Result<std::unique_ptr<Staging>> stageBytes(std::string const& sha, std::string const& bytes) override {
    auto s = std::make_unique<PgStaging>(*this, "p:" + randomHex(), sha, 0, false);
    if (Status st = s->append(bytes); !st) return st;
    return std::unique_ptr<Staging>(std::move(s));
  }

  Status remove(sql::Tx& tx, std::string const& sha) override {
    auto r = tx.exec("DELETE FROM chunks WHERE key = $1", {sha});
    return r ? Status::ok() : r.status();
  }

  Result<std::pair<int, uint64_t>> removeStale(double retention_seconds) override {
    auto tx = db_.beginPg();
    if (!tx) return tx.status();
    try {
      auto r = (*tx)->work().exec_params(
          "WITH stale AS (SELECT key FROM chunks WHERE key LIKE 'u:%' OR key LIKE 'p:%' GROUP BY key HAVING "
          "MAX(created_ms) < sigparam_now_ms() - $1), gone AS (DELETE FROM chunks WHERE key IN (SELECT key FROM stale) "
          "RETURNING key, len) SELECT COUNT(DISTINCT key), COALESCE(SUM(len), 0) FROM gone",
          static_cast<long long>(std::llround(retention_seconds * 1000)));
      (*tx)->work().commit();
      return std::make_pair(r[0][0].as<int>(), r[0][1].as<uint64_t>());
    } catch (std::exception const& e) {
      return (*tx)->fail("remove stale uploads", e);
    }
  }

 private:
  static std::string uploadKey(std::string const& owner_key, std::string const& sha) {
    return "u:" + owner_key + ":" + sha;
  }
  Result<uint64_t> stagedBytes(std::string const& key) {
    auto tx = db_.beginPg();
    if (!tx) return tx.status();
    try {
      auto r = (*tx)->work().exec_params("SELECT COALESCE(SUM(len), 0) FROM chunks WHERE key = $1", key);
      return r[0][0].as<uint64_t>();
    } catch (std::exception const& e) {
      return (*tx)->fail("staged bytes", e);
    }
  }
  void drop(std::string const& key) {
    auto tx = db_.beginPg();
    if (!tx) return;
    try {
      (*tx)->work().exec_params("DELETE FROM chunks WHERE key = $1", key);
      (*tx)->work().commit();
    } catch (std::exception const&) {
      // left for removeStale
    }
  }

  PostgresDriver& db_;
};

std::vector<sql::Migration> postgresMigrations() {
  return {{1,
           {"CREATE OR REPLACE FUNCTION sigparam_now_ms() RETURNS BIGINT LANGUAGE sql VOLATILE AS "
            "$$ SELECT (EXTRACT(EPOCH FROM clock_timestamp()) * 1000)::BIGINT $$",
            "CREATE TABLE jobs(seq BIGSERIAL PRIMARY KEY, id TEXT NOT NULL UNIQUE, client_id TEXT NOT NULL, "
            "request_id TEXT NOT NULL, state INTEGER NOT NULL, mesh_blob TEXT NOT NULL, mesh_name TEXT NOT NULL, "
            "signal_blob TEXT NOT NULL, signal_name TEXT NOT NULL, options TEXT NOT NULL, progress TEXT NOT NULL, "
            "attempt INTEGER NOT NULL, cancel_requested INTEGER NOT NULL, error_code TEXT NOT NULL, error_message "
            "TEXT NOT NULL, created_ms BIGINT NOT NULL, started_ms BIGINT NOT NULL, finished_ms BIGINT NOT NULL, "
            "artifacts TEXT NOT NULL, version BIGINT NOT NULL DEFAULT 1, lease_owner TEXT NOT NULL DEFAULT '', "
            "lease_expires_ms BIGINT NOT NULL DEFAULT 0, not_before_ms BIGINT NOT NULL DEFAULT 0)",
            "CREATE UNIQUE INDEX jobs_request ON jobs(client_id, request_id) WHERE request_id <> ''",
            "CREATE INDEX jobs_queue ON jobs(seq) WHERE state = 1",
            "CREATE INDEX jobs_leases ON jobs(lease_expires_ms) WHERE state = 2",
            "CREATE INDEX jobs_owner ON jobs(client_id, seq)",
            "CREATE INDEX jobs_finished ON jobs(finished_ms) WHERE state >= 3",
            "CREATE TABLE attempts(job_id TEXT NOT NULL, attempt INTEGER NOT NULL, replica TEXT NOT NULL, started_ms "
            "BIGINT NOT NULL, ended_ms BIGINT NOT NULL, outcome TEXT NOT NULL, error_code TEXT NOT NULL, "
            "error_message TEXT NOT NULL, PRIMARY KEY(job_id, attempt))",
            "CREATE TABLE job_blobs(job_id TEXT NOT NULL, sha256 TEXT NOT NULL, PRIMARY KEY(job_id, sha256))",
            "CREATE INDEX job_blobs_sha ON job_blobs(sha256)",
            "CREATE TABLE blobs(sha256 TEXT PRIMARY KEY, size BIGINT NOT NULL, created_ms BIGINT NOT NULL)",
            "CREATE TABLE blob_owners(owner TEXT NOT NULL, sha256 TEXT NOT NULL, last_used_ms BIGINT NOT NULL, "
            "PRIMARY KEY(owner, sha256))",
            "CREATE INDEX blob_owners_sha ON blob_owners(sha256)",
            // The bytes: uncompressed out of line (PNG and meshes gain little from pglz), keyed in
            // the C collation so that the prefix scans of staged keys use the index.
            "CREATE TABLE chunks(key TEXT COLLATE \"C\" NOT NULL, off BIGINT NOT NULL, len INTEGER NOT NULL, data BYTEA "
            "NOT NULL, created_ms BIGINT NOT NULL, PRIMARY KEY(key, off))",
            "ALTER TABLE chunks ALTER COLUMN data SET STORAGE EXTERNAL"},
           {}}};
}

}  // namespace

Result<std::shared_ptr<SqlStore>> makePostgresStore(PostgresOptions const& options) {
  if (options.url.rfind("postgres://", 0) != 0 && options.url.rfind("postgresql://", 0) != 0)
    return invalidArgument("--store: a PostgreSQL URL starts with postgres:// or postgresql://, got '" +
                           withoutPassword(options.url) + "'");
  auto driver = std::make_unique<PostgresDriver>(options);
  auto bytes = std::make_unique<PostgresBytes>(*driver);
  return std::make_shared<SqlStore>(std::move(driver), std::move(bytes), postgresMigrations());
}

}  // namespace sigparam::server
