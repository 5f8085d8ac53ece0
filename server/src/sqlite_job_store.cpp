// SqliteJobStore: one table of jobs in a WAL-mode SQLite database (sqlite3 C API).
#include <google/protobuf/util/json_util.h>
#include <sqlite3.h>

#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>

#include "job_store.h"
#include "sigparam/v1/sigparam.pb.h"
#include "sigparam/wire/bake_options.h"
#include "sigparam/wire/progress.h"

namespace sigparam::server {
namespace {

using nlohmann::json;

// The options and the progress are stored as the protobuf JSON of their wire messages
// (sigparam.v1.BakeOptions, sigparam.v1.Progress) with the proto field names, through the one
// conversion the server and the SDK share (sigparam/wire). Rows written before this form (every
// field by hand, 64-bit integers as JSON numbers) parse the same, since protobuf's JSON parser
// takes numbers for 64-bit fields; a field a row lacks keeps its default, and a field this server
// does not know is ignored.
template <class Message, class T>
Result<std::string> toJson(T const& value) {
  Message m;
  wire::toProto(value, &m);
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  std::string out;
  auto st = google::protobuf::util::MessageToJsonString(m, &out, o);
  if (!st.ok()) return internalError("to JSON: " + st.ToString());
  return out;
}

template <class Message>
auto fromJson(std::string const& text) -> Result<decltype(wire::fromProto(Message()))> {
  Message m;
  google::protobuf::util::JsonParseOptions o;
  o.ignore_unknown_fields = true;
  auto st = google::protobuf::util::JsonStringToMessage(text, &m, o);
  if (!st.ok()) return internalError(st.ToString());
  return wire::fromProto(m);
}

json artifactsToJson(std::vector<ArtifactRecord> const& a) {
  json arr = json::array();
  for (auto const& x : a) arr.push_back({{"name", x.name}, {"blob_id", x.blob_id}, {"size", x.size}});
  return arr;
}

std::vector<ArtifactRecord> artifactsFromJson(json const& j) {
  std::vector<ArtifactRecord> out;
  for (auto const& x : j)
    out.push_back({x.value("name", std::string()), x.value("blob_id", std::string()),
                   x.value("size", uint64_t{0})});
  return out;
}

struct StmtDeleter {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Stmt = std::unique_ptr<sqlite3_stmt, StmtDeleter>;

constexpr char const* kColumns =
    "seq, id, client_id, request_id, state, mesh_blob, mesh_name, signal_blob, signal_name, options, "
    "progress, attempt, cancel_requested, error_code, error_message, created_ms, started_ms, "
    "finished_ms, artifacts";

class SqliteJobStore final : public JobStore {
 public:
  explicit SqliteJobStore(sqlite3* db) : db_(db) {}
  ~SqliteJobStore() override { sqlite3_close(db_); }

  Status init() {
    char const* sql =
        "PRAGMA journal_mode=WAL;"
        "PRAGMA synchronous=FULL;"
        "CREATE TABLE IF NOT EXISTS jobs("
        " seq INTEGER PRIMARY KEY AUTOINCREMENT,"
        " id TEXT NOT NULL UNIQUE,"
        " client_id TEXT NOT NULL,"
        " request_id TEXT NOT NULL,"
        " state INTEGER NOT NULL,"
        " mesh_blob TEXT NOT NULL, mesh_name TEXT NOT NULL,"
        " signal_blob TEXT NOT NULL, signal_name TEXT NOT NULL,"
        " options TEXT NOT NULL,"
        " progress TEXT NOT NULL,"
        " attempt INTEGER NOT NULL,"
        " cancel_requested INTEGER NOT NULL,"
        " error_code TEXT NOT NULL, error_message TEXT NOT NULL,"
        " created_ms INTEGER NOT NULL, started_ms INTEGER NOT NULL, finished_ms INTEGER NOT NULL,"
        " artifacts TEXT NOT NULL);"
        "CREATE UNIQUE INDEX IF NOT EXISTS jobs_request ON jobs(client_id, request_id)"
        " WHERE request_id <> '';"
        "CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state);";
    char* err = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
      std::string m = err ? err : "?";
      sqlite3_free(err);
      return internalError("sqlite schema: " + m);
    }
    sqlite3_busy_timeout(db_, 5000);
    return Status::ok();
  }

  Status insert(JobRecord& rec) override {
    std::lock_guard lock(mu_);
    auto st = prepare(
        "INSERT INTO jobs(id, client_id, request_id, state, mesh_blob, mesh_name, signal_blob, "
        "signal_name, options, progress, attempt, cancel_requested, error_code, error_message, "
        "created_ms, started_ms, finished_ms, artifacts) VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    if (!st) return st.status();
    if (Status b = bindAll(st->get(), rec, 1); !b) return b;
    int rc = sqlite3_step(st->get());
    if (rc == SQLITE_CONSTRAINT)
      return Status(StatusCode::kFailedPrecondition, "request_id already used: " + rec.request_id);
    if (rc != SQLITE_DONE) return error("insert");
    rec.seq = sqlite3_last_insert_rowid(db_);
    return Status::ok();
  }

  Status update(JobRecord const& rec) override {
    std::lock_guard lock(mu_);
    auto st = prepare(
        "UPDATE jobs SET id=?, client_id=?, request_id=?, state=?, mesh_blob=?, mesh_name=?, "
        "signal_blob=?, signal_name=?, options=?, progress=?, attempt=?, cancel_requested=?, "
        "error_code=?, error_message=?, created_ms=?, started_ms=?, finished_ms=?, artifacts=? "
        "WHERE id=?1");
    if (!st) return st.status();
    if (Status b = bindAll(st->get(), rec, 1); !b) return b;
    if (sqlite3_step(st->get()) != SQLITE_DONE) return error("update");
    if (sqlite3_changes(db_) != 1) return notFound("job " + rec.id + " not in the store");
    return Status::ok();
  }

  Result<std::optional<JobRecord>> get(std::string const& id) override {
    std::lock_guard lock(mu_);
    auto st = prepare(std::string("SELECT ") + kColumns + " FROM jobs WHERE id=?");
    if (!st) return st.status();
    sqlite3_bind_text(st->get(), 1, id.c_str(), -1, SQLITE_TRANSIENT);
    return one(st->get());
  }

  Result<std::optional<JobRecord>> findByRequestId(std::string const& client_id,
                                                   std::string const& request_id) override {
    std::lock_guard lock(mu_);
    auto st = prepare(std::string("SELECT ") + kColumns +
                      " FROM jobs WHERE client_id=? AND request_id=?");
    if (!st) return st.status();
    sqlite3_bind_text(st->get(), 1, client_id.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st->get(), 2, request_id.c_str(), -1, SQLITE_TRANSIENT);
    return one(st->get());
  }

  Result<JobPage> list(int page_size, int64_t before_seq) override {
    std::lock_guard lock(mu_);
    auto st = prepare(std::string("SELECT ") + kColumns +
                      " FROM jobs WHERE seq < ? ORDER BY seq DESC LIMIT ?");
    if (!st) return st.status();
    sqlite3_bind_int64(st->get(), 1, before_seq > 0 ? before_seq : INT64_MAX);
    sqlite3_bind_int(st->get(), 2, page_size + 1);
    JobPage page;
    int rc;
    while ((rc = sqlite3_step(st->get())) == SQLITE_ROW) {
      auto r = row(st->get());
      if (!r) return r.status();
      page.jobs.push_back(std::move(*r));
    }
    if (rc != SQLITE_DONE) return error("list");
    if (static_cast<int>(page.jobs.size()) > page_size) {
      page.jobs.pop_back();
      page.next_before_seq = page.jobs.back().seq;
    }
    return page;
  }

  Result<std::vector<JobRecord>> listUnfinished() override {
    std::lock_guard lock(mu_);
    auto st = prepare(std::string("SELECT ") + kColumns +
                      " FROM jobs WHERE state IN (1, 2) ORDER BY seq ASC");
    if (!st) return st.status();
    std::vector<JobRecord> out;
    int rc;
    while ((rc = sqlite3_step(st->get())) == SQLITE_ROW) {
      auto r = row(st->get());
      if (!r) return r.status();
      out.push_back(std::move(*r));
    }
    if (rc != SQLITE_DONE) return error("listUnfinished");
    return out;
  }

 private:
  Status error(char const* what) {
    return internalError(std::string("sqlite ") + what + ": " + sqlite3_errmsg(db_));
  }

  Result<Stmt> prepare(std::string const& sql) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) return error("prepare");
    return Stmt(s);
  }

  static void text(sqlite3_stmt* s, int i, std::string const& v) {
    sqlite3_bind_text(s, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  }

  static Status bindAll(sqlite3_stmt* s, JobRecord const& r, int i) {
    auto options = toJson<v1::BakeOptions>(r.options);
    if (!options) return internalError("job " + r.id + ": options " + options.status().message());
    auto progress = toJson<v1::Progress>(r.progress);
    if (!progress)
      return internalError("job " + r.id + ": progress " + progress.status().message());
    text(s, i++, r.id);
    text(s, i++, r.client_id);
    text(s, i++, r.request_id);
    sqlite3_bind_int(s, i++, static_cast<int>(r.state));
    text(s, i++, r.mesh_blob_id);
    text(s, i++, r.mesh_name);
    text(s, i++, r.signal_blob_id);
    text(s, i++, r.signal_name);
    text(s, i++, *options);
    text(s, i++, *progress);
    sqlite3_bind_int(s, i++, r.attempt);
    sqlite3_bind_int(s, i++, r.cancel_requested ? 1 : 0);
    text(s, i++, r.error_code);
    text(s, i++, r.error_message);
    sqlite3_bind_int64(s, i++, r.created_ms);
    sqlite3_bind_int64(s, i++, r.started_ms);
    sqlite3_bind_int64(s, i++, r.finished_ms);
    text(s, i++, artifactsToJson(r.artifacts).dump());
    return Status::ok();
  }

  static std::string col(sqlite3_stmt* s, int i) {
    auto p = reinterpret_cast<char const*>(sqlite3_column_text(s, i));
    return p ? std::string(p, static_cast<size_t>(sqlite3_column_bytes(s, i))) : std::string();
  }

  // The record of the current row; INTERNAL when its options or progress do not parse.
  static Result<JobRecord> row(sqlite3_stmt* s) {
    JobRecord r;
    int i = 0;
    r.seq = sqlite3_column_int64(s, i++);
    r.id = col(s, i++);
    r.client_id = col(s, i++);
    r.request_id = col(s, i++);
    r.state = static_cast<JobState>(sqlite3_column_int(s, i++));
    r.mesh_blob_id = col(s, i++);
    r.mesh_name = col(s, i++);
    r.signal_blob_id = col(s, i++);
    r.signal_name = col(s, i++);
    auto options = fromJson<v1::BakeOptions>(col(s, i++));
    if (!options)
      return internalError("job " + r.id + ": stored options: " + options.status().message());
    r.options = std::move(*options);
    auto progress = fromJson<v1::Progress>(col(s, i++));
    if (!progress)
      return internalError("job " + r.id + ": stored progress: " + progress.status().message());
    r.progress = std::move(*progress);
    r.attempt = sqlite3_column_int(s, i++);
    r.cancel_requested = sqlite3_column_int(s, i++) != 0;
    r.error_code = col(s, i++);
    r.error_message = col(s, i++);
    r.created_ms = sqlite3_column_int64(s, i++);
    r.started_ms = sqlite3_column_int64(s, i++);
    r.finished_ms = sqlite3_column_int64(s, i++);
    json a = json::parse(col(s, i++), nullptr, false);
    if (a.is_array()) r.artifacts = artifactsFromJson(a);
    return r;
  }

  Result<std::optional<JobRecord>> one(sqlite3_stmt* s) {
    int rc = sqlite3_step(s);
    if (rc == SQLITE_ROW) {
      auto r = row(s);
      if (!r) return r.status();
      return std::optional<JobRecord>(std::move(*r));
    }
    if (rc == SQLITE_DONE) return std::optional<JobRecord>();
    return error("select");
  }

  std::mutex mu_;
  sqlite3* db_;
};

}  // namespace

Result<std::unique_ptr<JobStore>> openSqliteJobStore(std::string const& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                      nullptr) != SQLITE_OK) {
    std::string m = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return internalError("cannot open " + path + ": " + m);
  }
  auto store = std::make_unique<SqliteJobStore>(db);
  Status st = store->init();
  if (!st) return st;
  return std::unique_ptr<JobStore>(std::move(store));
}

}  // namespace sigparam::server
