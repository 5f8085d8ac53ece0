// SqlStore: JobStore and BlobStore once, in the SQL both SQLite and PostgreSQL speak.
//
// Tables (the dialects' migrations create them: sqlite_store.cpp, postgres_store.cpp):
//   jobs(seq, id, client_id = the owner, request_id, state, mesh_blob, mesh_name, signal_blob,
//        signal_name, options, progress, attempt, cancel_requested, error_code, error_message,
//        created_ms, started_ms, finished_ms, artifacts, version, lease_owner, lease_expires_ms,
//        not_before_ms)                     unique (client_id, request_id) where request_id <> ''
//   attempts(job_id, attempt, replica, started_ms, ended_ms, outcome, error_code, error_message)
//   job_blobs(job_id, sha256)              the blobs a job uses (mesh, signal, artifacts)
//   blobs(sha256, size, created_ms)        the blobs whose bytes exist
//   blob_owners(owner, sha256, last_used_ms)  who holds which blob
// Times are the database's clock (sigparam_now_ms()); options and progress are the protobuf JSON of
// their wire messages.
#include "sql_store.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "sigparam/v1/sigparam.pb.h"
#include "sigparam/wire/bake_options.h"
#include "sigparam/wire/progress.h"
#include "sigparam/wire/sha256.h"

namespace sigparam::server {
namespace {

using nlohmann::json;
using sql::Value;

constexpr char kJobsChannel[] = "sigparam_jobs";
constexpr char kQueueChannel[] = "sigparam_queue";

// The options and the progress are stored as the protobuf JSON of their wire messages
// (sigparam.v1.BakeOptions, sigparam.v1.Progress) with the proto field names, through the one
// conversion the server and the SDK share (sigparam/wire). Rows written by earlier servers (every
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

std::string artifactsToJson(std::vector<ArtifactRecord> const& a) {
  json arr = json::array();
  for (auto const& x : a) arr.push_back({{"name", x.name}, {"blob_id", x.blob_id}, {"size", x.size}});
  return arr.dump();
}

std::vector<ArtifactRecord> artifactsFromJson(std::string const& text) {
  std::vector<ArtifactRecord> out;
  json j = json::parse(text, nullptr, false);
  if (!j.is_array()) return out;
  for (auto const& x : j)
    out.push_back({x.value("name", std::string()), x.value("blob_id", std::string()),
                   x.value("size", uint64_t{0})});
  return out;
}

constexpr char const* kJobColumns =
    "seq, id, client_id, request_id, state, mesh_blob, mesh_name, signal_blob, signal_name, options, "
    "progress, attempt, cancel_requested, error_code, error_message, created_ms, started_ms, "
    "finished_ms, artifacts, version, lease_owner";

std::string selectJobs(std::string const& where) { return std::string("SELECT ") + kJobColumns + " FROM jobs " + where; }

// The record of a row of kJobColumns; INTERNAL when its options or progress do not parse.
Result<JobRecord> jobFromRow(sql::Row const& row) {
  JobRecord r;
  size_t i = 0;
  r.seq = row.i64(i++);
  r.id = row.str(i++);
  r.owner = row.str(i++);
  r.request_id = row.str(i++);
  r.state = static_cast<JobState>(row.i64(i++));
  r.mesh_blob_id = row.str(i++);
  r.mesh_name = row.str(i++);
  r.signal_blob_id = row.str(i++);
  r.signal_name = row.str(i++);
  auto options = fromJson<v1::BakeOptions>(row.str(i++));
  if (!options) return internalError("job " + r.id + ": stored options: " + options.status().message());
  r.options = std::move(*options);
  auto progress = fromJson<v1::Progress>(row.str(i++));
  if (!progress) return internalError("job " + r.id + ": stored progress: " + progress.status().message());
  r.progress = std::move(*progress);
  r.attempt = static_cast<int>(row.i64(i++));
  r.cancel_requested = row.i64(i++) != 0;
  r.error_code = row.str(i++);
  r.error_message = row.str(i++);
  r.created_ms = row.i64(i++);
  r.started_ms = row.i64(i++);
  r.finished_ms = row.i64(i++);
  r.artifacts = artifactsFromJson(row.str(i++));
  r.version = static_cast<uint64_t>(row.i64(i++));
  r.lease_owner = row.str(i++);
  return r;
}

// The records of rows, with their attempts.
Result<std::vector<JobRecord>> jobsWithAttempts(sql::Tx& tx, sql::Rows const& rows) {
  std::vector<JobRecord> out;
  std::vector<Value> ids;
  for (auto const& row : rows) {
    auto r = jobFromRow(row);
    if (!r) return r.status();
    ids.emplace_back(r->id);
    out.push_back(std::move(*r));
  }
  if (out.empty()) return out;
  auto a = tx.exec(
      "SELECT job_id, attempt, replica, started_ms, ended_ms, outcome, error_code, error_message FROM "
      "attempts WHERE job_id IN (" + sql::placeholders(1, ids.size()) + ") ORDER BY job_id, attempt",
      ids);
  if (!a) return a.status();
  for (auto const& row : *a)
    for (JobRecord& r : out)
      if (r.id == row.str(0))
        r.attempts.push_back({static_cast<int>(row.i64(1)), row.str(2), row.i64(3), row.i64(4), row.str(5),
                              row.str(6), row.str(7)});
  return out;
}

Result<std::optional<JobRecord>> oneJob(sql::Tx& tx, std::string const& where, std::vector<Value> const& params) {
  auto rows = tx.exec(selectJobs(where), params);
  if (!rows) return rows.status();
  auto jobs = jobsWithAttempts(tx, *rows);
  if (!jobs) return jobs.status();
  if (jobs->empty()) return std::optional<JobRecord>();
  return std::optional<JobRecord>(std::move(jobs->front()));
}

// "WHERE id = $1 AND (client_id = $2 OR $3 = 1)": the job as the caller may see it.
std::vector<Value> visibleParams(std::string const& id, Caller const& c) {
  return {id, c.id, int64_t{c.admin ? 1 : 0}};
}
constexpr char kVisibleJob[] = "WHERE id = $1 AND (client_id = $2 OR $3 = 1)";

std::string jobsPayload(std::string const& id, int64_t version, bool cancel) {
  return id + " " + std::to_string(version) + " " + (cancel ? "1" : "0");
}

// The wait before retry number `attempt` + 1: backoff_seconds·2^(attempt-1), at most
// max_backoff_seconds, times a uniform jitter in [0.5, 1] so that re-queued jobs spread out.
int64_t retryDelayMs(RetryPolicy const& p, int attempt) {
  static thread_local std::mt19937_64 rng(std::random_device{}());
  double base = std::min(p.max_backoff_seconds, p.backoff_seconds * std::ldexp(1.0, std::max(0, attempt - 1)));
  double jitter = std::uniform_real_distribution<double>(0.5, 1.0)(rng);
  return static_cast<int64_t>(std::llround(base * jitter * 1000));
}

// Ends a job FAILED after its last attempt (the dead letter): the message lists every attempt.
Status failAfterLastAttempt(sql::Tx& tx, std::string const& id, RetryPolicy const& policy) {
  auto rows = tx.exec(
      "SELECT attempt, replica, outcome, error_code, error_message FROM attempts WHERE job_id = $1 ORDER BY attempt",
      {id});
  if (!rows) return rows.status();
  std::string msg = "gave up after " + std::to_string(rows->size()) + " attempt(s) (--max-attempts " +
                    std::to_string(policy.max_attempts) + "):";
  for (auto const& r : *rows)
    msg += " #" + r.str(0) + " on " + r.str(1) + ": " + r.str(2) + (r.str(3).empty() ? "" : " " + r.str(3)) +
           (r.str(4).empty() ? "" : " (" + r.str(4) + ")") + ";";
  msg.pop_back();
  auto up = tx.exec(
      "UPDATE jobs SET state = 4, error_code = 'UNAVAILABLE', error_message = $2, finished_ms = sigparam_now_ms(), "
      "lease_owner = '', lease_expires_ms = 0, version = version + 1 WHERE id = $1 RETURNING version",
      {id, msg});
  if (!up) return up.status();
  if (!up->empty()) tx.notify(kJobsChannel, jobsPayload(id, up->front().i64(0), false));
  return Status::ok();
}

// Ends attempt `attempt` of job `id` (still open) with outcome.
Status endAttempt(sql::Tx& tx, std::string const& id, int attempt, std::string const& outcome,
                  std::string const& code, std::string const& message) {
  auto r = tx.exec(
      "UPDATE attempts SET ended_ms = sigparam_now_ms(), outcome = $3, error_code = $4, error_message = $5 "
      "WHERE job_id = $1 AND attempt = $2 AND outcome = ''",
      {id, int64_t{attempt}, outcome, code, message});
  return r ? Status::ok() : r.status();
}

Status leaseLost(std::string const& replica, Lease const& lease) {
  return Status(StatusCode::kFailedPrecondition, "job " + lease.id + " attempt " + std::to_string(lease.attempt) +
                                                     ": replica " + replica + " no longer holds its lease");
}

}  // namespace

// ------------------------------------------------------------------------------------ setup

SqlStore::SqlStore(std::unique_ptr<sql::Driver> db, std::unique_ptr<BlobBytes> bytes,
                   std::vector<sql::Migration> migrations)
    : db_(std::move(db)), bytes_(std::move(bytes)), migrations_(std::move(migrations)) {
  db_->setNotifyHandler([this](std::string const& ch, std::string const& payload) { dispatch(ch, payload); });
}

SqlStore::~SqlStore() { db_->stopNotifications(); }

Status SqlStore::open() {
  std::lock_guard lock(open_mu_);
  if (schema_version_ > 0) return Status::ok();
  auto v = sql::migrate(*db_, migrations_);
  if (!v) return v.status();
  schema_version_ = *v;
  return Status::ok();
}

Result<std::unique_ptr<sql::Tx>> SqlStore::begin(bool write) {
  if (Status st = ready(); !st) return st;
  return db_->begin(write);
}

Status SqlStore::ready() const {
  if (schema_version_ == 0)
    return Status(StatusCode::kUnavailable, "the job store " + db_->describe() + " is not open yet");
  return Status::ok();
}

std::string SqlStore::describe() const { return db_->describe(); }

Status SqlStore::expireAllLeases() {
  auto tx = begin(true);
  if (!tx) return tx.status();
  auto r = (**tx).exec("UPDATE jobs SET lease_expires_ms = 0 WHERE state = 2");
  if (!r) return r.status();
  return (**tx).commit();
}

Status SqlStore::ping() {
  if (Status st = open(); !st) return st;
  auto tx = begin(false);
  if (!tx) return tx.status();
  auto r = (*tx)->exec("SELECT 1");
  return r ? Status::ok() : r.status();
}

void SqlStore::addListener(StoreListener* l) {
  std::lock_guard lock(listeners_mu_);
  listeners_.push_back(l);
}

void SqlStore::startNotifications() { db_->startNotifications(); }
void SqlStore::stopNotifications() { db_->stopNotifications(); }

void SqlStore::dispatch(std::string const& channel, std::string const& payload) {
  std::lock_guard lock(listeners_mu_);
  if (channel == kQueueChannel) {
    for (auto* l : listeners_) l->queueChanged();
  } else if (channel == kJobsChannel) {
    auto sp1 = payload.find(' ');
    auto sp2 = payload.find(' ', sp1 == std::string::npos ? sp1 : sp1 + 1);
    if (sp1 == std::string::npos || sp2 == std::string::npos) return;
    std::string id = payload.substr(0, sp1);
    uint64_t version = std::strtoull(payload.c_str() + sp1 + 1, nullptr, 10);
    bool cancel = payload.compare(sp2 + 1, std::string::npos, "1") == 0;
    for (auto* l : listeners_) l->jobChanged(id, version, cancel);
  } else if (channel.empty()) {
    for (auto* l : listeners_) l->resync();
  }
}

// ------------------------------------------------------------------------------------ jobs

Result<InsertResult> SqlStore::insert(JobRecord rec, SubmitLimits const& limits) {
  auto options = toJson<v1::BakeOptions>(rec.options);
  if (!options) return options.status();
  auto tx = begin(true);
  if (!tx) return tx.status();
  sql::Tx& t = **tx;
  // One submission of an identity at a time: its quota and its request ids are checked exactly.
  if (Status st = t.lock("owner:" + rec.owner); !st) return st;
  if (!rec.request_id.empty()) {
    auto existing = oneJob(t, "WHERE client_id = $1 AND request_id = $2", {rec.owner, rec.request_id});
    if (!existing) return existing.status();
    if (*existing) return InsertResult{std::move(**existing), true};
  }
  if (limits.max_unfinished_per_owner > 0) {
    auto n = t.exec("SELECT COUNT(*) FROM jobs WHERE client_id = $1 AND state IN (1, 2)", {rec.owner});
    if (!n) return n.status();
    if (n->front().i64(0) >= limits.max_unfinished_per_owner)
      return resourceExhausted("client " + rec.owner + " has " + n->front().str(0) +
                               " unfinished jobs (--max-jobs-per-client " +
                               std::to_string(limits.max_unfinished_per_owner) + ")");
  }
  // The bound of the whole queue is counted without a lock of its own: concurrent submissions of
  // different identities may pass it together, by at most their number.
  auto q = t.exec("SELECT COUNT(*) FROM jobs WHERE state = 1");
  if (!q) return q.status();
  if (q->front().i64(0) >= limits.queue_size)
    return resourceExhausted("queue full: " + q->front().str(0) + " jobs waiting (--queue-size " +
                             std::to_string(limits.queue_size) + "); retry later");
  auto ins = t.exec(
      "INSERT INTO jobs(id, client_id, request_id, state, mesh_blob, mesh_name, signal_blob, signal_name, "
      "options, progress, attempt, cancel_requested, error_code, error_message, created_ms, started_ms, "
      "finished_ms, artifacts, version, lease_owner, lease_expires_ms, not_before_ms) VALUES ($1, $2, $3, 1, $4, "
      "$5, $6, $7, $8, '{}', 0, 0, '', '', sigparam_now_ms(), 0, 0, '[]', 1, '', 0, 0) ON CONFLICT DO NOTHING "
      "RETURNING seq",
      {rec.id, rec.owner, rec.request_id, rec.mesh_blob_id, rec.mesh_name, rec.signal_blob_id, rec.signal_name,
       *options});
  if (!ins) return ins.status();
  if (ins->empty()) return internalError("job " + rec.id + ": not inserted (its id exists)");
  for (std::string const* sha : {&rec.mesh_blob_id, &rec.signal_blob_id}) {
    if (sha->empty()) continue;
    auto r = t.exec("INSERT INTO job_blobs(job_id, sha256) VALUES ($1, $2) ON CONFLICT DO NOTHING", {rec.id, *sha});
    if (!r) return r.status();
    r = t.exec("UPDATE blob_owners SET last_used_ms = sigparam_now_ms() WHERE owner = $1 AND sha256 = $2",
               {rec.owner, *sha});
    if (!r) return r.status();
  }
  auto job = oneJob(t, "WHERE id = $1", {rec.id});
  if (!job) return job.status();
  t.notify(kQueueChannel, "");
  t.notify(kJobsChannel, jobsPayload(rec.id, 1, false));
  if (Status st = t.commit(); !st) return st;
  return InsertResult{std::move(**job), false};
}

Result<std::optional<JobRecord>> SqlStore::get(std::string const& id, Caller const& caller) {
  auto tx = begin(false);
  if (!tx) return tx.status();
  return oneJob(**tx, kVisibleJob, visibleParams(id, caller));
}

Result<JobPage> SqlStore::list(Caller const& caller, int page_size, int64_t before_seq) {
  auto tx = begin(false);
  if (!tx) return tx.status();
  auto rows = (**tx).exec(selectJobs("WHERE seq < $1 AND (client_id = $2 OR $3 = 1) ORDER BY seq DESC LIMIT $4"),
                          {before_seq > 0 ? before_seq : INT64_MAX, caller.id, int64_t{caller.admin ? 1 : 0},
                           int64_t{page_size + 1}});
  if (!rows) return rows.status();
  auto jobs = jobsWithAttempts(**tx, *rows);
  if (!jobs) return jobs.status();
  JobPage page;
  page.jobs = std::move(*jobs);
  if (static_cast<int>(page.jobs.size()) > page_size) {
    page.jobs.pop_back();
    page.next_before_seq = page.jobs.back().seq;
  }
  return page;
}

Result<JobRecord> SqlStore::cancel(std::string const& id, Caller const& caller) {
  auto tx = begin(true);
  if (!tx) return tx.status();
  sql::Tx& t = **tx;
  auto row = t.exec(std::string("SELECT state FROM jobs ") + kVisibleJob + db_->forUpdate(), visibleParams(id, caller));
  if (!row) return row.status();
  if (row->empty()) return notFound("job '" + id.substr(0, 80) + "' not found");
  auto state = static_cast<JobState>(row->front().i64(0));
  if (isTerminal(state))
    return Status(StatusCode::kFailedPrecondition,
                  "job " + id + " already finished (" + jobStateName(state) + "); nothing to cancel");
  auto up = state == JobState::kQueued
                ? t.exec("UPDATE jobs SET state = 5, cancel_requested = 1, error_code = 'CANCELLED', error_message = "
                         "'cancelled by the client while queued', finished_ms = sigparam_now_ms(), version = version + 1 "
                         "WHERE id = $1 RETURNING version",
                         {id})
                : t.exec("UPDATE jobs SET cancel_requested = 1, version = version + 1 WHERE id = $1 RETURNING version",
                         {id});
  if (!up) return up.status();
  auto job = oneJob(t, "WHERE id = $1", {id});
  if (!job) return job.status();
  t.notify(kJobsChannel, jobsPayload(id, up->front().i64(0), true));
  if (Status st = t.commit(); !st) return st;
  return std::move(**job);
}

Result<Claimed> SqlStore::claim(std::string const& replica, double lease_seconds) {
  auto tx = begin(true);
  if (!tx) return tx.status();
  sql::Tx& t = **tx;
  auto next = t.exec(std::string("SELECT id FROM jobs WHERE state = 1 AND not_before_ms <= sigparam_now_ms() "
                                 "ORDER BY seq LIMIT 1") + db_->skipLocked());
  if (!next) return next.status();
  Claimed out;
  if (next->empty()) {
    auto wait = t.exec("SELECT MIN(not_before_ms) - sigparam_now_ms() FROM jobs WHERE state = 1");
    if (!wait) return wait.status();
    out.retry_in_ms = wait->empty() || wait->front().isNull(0) ? 0 : std::max<int64_t>(1, wait->front().i64(0));
    if (Status st = t.commit(); !st) return st;
    return out;
  }
  std::string id = next->front().str(0);
  auto up = t.exec(
      "UPDATE jobs SET state = 2, attempt = attempt + 1, started_ms = sigparam_now_ms(), progress = '{}', "
      "lease_owner = $2, lease_expires_ms = sigparam_now_ms() + $3, version = version + 1 WHERE id = $1 "
      "RETURNING attempt, version",
      {id, replica, static_cast<int64_t>(std::llround(lease_seconds * 1000))});
  if (!up) return up.status();
  auto ins = t.exec(
      "INSERT INTO attempts(job_id, attempt, replica, started_ms, ended_ms, outcome, error_code, error_message) "
      "VALUES ($1, $2, $3, sigparam_now_ms(), 0, '', '', '')",
      {id, up->front().i64(0), replica});
  if (!ins) return ins.status();
  auto job = oneJob(t, "WHERE id = $1", {id});
  if (!job) return job.status();
  t.notify(kJobsChannel, jobsPayload(id, up->front().i64(1), false));
  if (Status st = t.commit(); !st) return st;
  out.job = std::move(*job);
  return out;
}

Result<std::vector<LeaseCheck>> SqlStore::renew(std::string const& replica, std::vector<Lease> const& leases,
                                                double lease_seconds) {
  std::vector<LeaseCheck> out;
  if (leases.empty()) return out;
  auto tx = begin(true);
  if (!tx) return tx.status();
  for (Lease const& l : leases) {
    auto r = (**tx).exec(
        "UPDATE jobs SET lease_expires_ms = sigparam_now_ms() + $4 WHERE id = $1 AND attempt = $2 AND "
        "lease_owner = $3 AND state = 2 RETURNING cancel_requested",
        {l.id, int64_t{l.attempt}, replica, static_cast<int64_t>(std::llround(lease_seconds * 1000))});
    if (!r) return r.status();
    out.push_back({l.id, !r->empty(), !r->empty() && r->front().i64(0) != 0});
  }
  if (Status st = (**tx).commit(); !st) return st;
  return out;
}

Status SqlStore::saveProgress(std::string const& replica, Lease const& lease, Progress const& p,
                              double lease_seconds) {
  auto progress = toJson<v1::Progress>(p);
  if (!progress) return progress.status();
  auto tx = begin(true);
  if (!tx) return tx.status();
  auto r = (**tx).exec(
      "UPDATE jobs SET progress = $4, version = version + 1, lease_expires_ms = sigparam_now_ms() + $5 WHERE "
      "id = $1 AND attempt = $2 AND lease_owner = $3 AND state = 2 RETURNING version, cancel_requested",
      {lease.id, int64_t{lease.attempt}, replica, *progress, static_cast<int64_t>(std::llround(lease_seconds * 1000))});
  if (!r) return r.status();
  if (r->empty()) return leaseLost(replica, lease);
  (**tx).notify(kJobsChannel, jobsPayload(lease.id, r->front().i64(0), r->front().i64(1) != 0));
  return (**tx).commit();
}

Status SqlStore::finish(std::string const& replica, Lease const& lease, Finish const& f) {
  auto progress = toJson<v1::Progress>(f.progress);
  if (!progress) return progress.status();
  auto tx = begin(true);
  if (!tx) return tx.status();
  sql::Tx& t = **tx;
  auto r = t.exec(
      "UPDATE jobs SET state = $4, error_code = $5, error_message = $6, artifacts = $7, progress = $8, finished_ms = "
      "sigparam_now_ms(), lease_owner = '', lease_expires_ms = 0, version = version + 1 WHERE id = $1 AND "
      "attempt = $2 AND lease_owner = $3 AND state = 2 RETURNING version",
      {lease.id, int64_t{lease.attempt}, replica, int64_t{static_cast<int>(f.state)}, f.error_code, f.error_message,
       artifactsToJson(f.artifacts), *progress});
  if (!r) return r.status();
  if (r->empty()) {
    // A retry of a finish whose commit was in doubt finds its own outcome: that is success.
    auto mine = t.exec("SELECT outcome FROM attempts WHERE job_id = $1 AND attempt = $2 AND replica = $3",
                       {lease.id, int64_t{lease.attempt}, replica});
    if (!mine) return mine.status();
    if (!mine->empty() && mine->front().str(0) == jobStateName(f.state)) return Status::ok();
    return leaseLost(replica, lease);
  }
  if (Status st = endAttempt(t, lease.id, lease.attempt, jobStateName(f.state), f.error_code, f.error_message); !st)
    return st;
  for (ArtifactRecord const& a : f.artifacts) {
    auto jb = t.exec("INSERT INTO job_blobs(job_id, sha256) VALUES ($1, $2) ON CONFLICT DO NOTHING", {lease.id, a.blob_id});
    if (!jb) return jb.status();
  }
  t.notify(kJobsChannel, jobsPayload(lease.id, r->front().i64(0), false));
  return t.commit();
}

Status SqlStore::release(std::string const& replica, Lease const& lease, std::string const& reason,
                         RetryPolicy const& policy) {
  auto tx = begin(true);
  if (!tx) return tx.status();
  sql::Tx& t = **tx;
  auto held = t.exec(std::string("SELECT attempt FROM jobs WHERE id = $1 AND attempt = $2 AND lease_owner = $3 "
                                 "AND state = 2") + db_->forUpdate(),
                     {lease.id, int64_t{lease.attempt}, replica});
  if (!held) return held.status();
  if (held->empty()) return leaseLost(replica, lease);
  if (Status st = endAttempt(t, lease.id, lease.attempt, "INTERRUPTED", "UNAVAILABLE", reason); !st) return st;
  if (lease.attempt >= policy.max_attempts) {
    if (Status st = failAfterLastAttempt(t, lease.id, policy); !st) return st;
  } else {
    auto r = t.exec(
        "UPDATE jobs SET state = 1, lease_owner = '', lease_expires_ms = 0, not_before_ms = 0, progress = '{}', "
        "version = version + 1 WHERE id = $1 RETURNING version",
        {lease.id});
    if (!r) return r.status();
    t.notify(kJobsChannel, jobsPayload(lease.id, r->front().i64(0), false));
    t.notify(kQueueChannel, "");
  }
  return t.commit();
}

Result<Reaped> SqlStore::reap(RetryPolicy const& policy) {
  auto tx = begin(true);
  if (!tx) return tx.status();
  sql::Tx& t = **tx;
  auto expired = t.exec(std::string("SELECT id, attempt, lease_owner, cancel_requested FROM jobs WHERE state = 2 AND "
                                    "lease_expires_ms < sigparam_now_ms() ORDER BY seq LIMIT 100") +
                        db_->skipLocked());
  if (!expired) return expired.status();
  Reaped out;
  for (auto const& row : *expired) {
    std::string id = row.str(0);
    int attempt = static_cast<int>(row.i64(1));
    if (Status st = endAttempt(t, id, attempt, "LEASE_EXPIRED", "UNAVAILABLE",
                               "replica " + row.str(2) + " stopped renewing its lease (it stopped, or lost the database)");
        !st)
      return st;
    if (row.i64(3) != 0) {  // cancelled while its replica was gone
      auto r = t.exec(
          "UPDATE jobs SET state = 5, error_code = 'CANCELLED', error_message = 'cancelled by the client', "
          "finished_ms = sigparam_now_ms(), lease_owner = '', lease_expires_ms = 0, version = version + 1 WHERE id = $1 "
          "RETURNING version",
          {id});
      if (!r) return r.status();
      t.notify(kJobsChannel, jobsPayload(id, r->front().i64(0), true));
      out.failed.push_back(id);
    } else if (attempt >= policy.max_attempts) {
      if (Status st = failAfterLastAttempt(t, id, policy); !st) return st;
      out.failed.push_back(id);
    } else {
      auto r = t.exec(
          "UPDATE jobs SET state = 1, lease_owner = '', lease_expires_ms = 0, not_before_ms = sigparam_now_ms() + $2, "
          "progress = '{}', version = version + 1 WHERE id = $1 RETURNING version",
          {id, retryDelayMs(policy, attempt)});
      if (!r) return r.status();
      t.notify(kJobsChannel, jobsPayload(id, r->front().i64(0), false));
      out.requeued.push_back(id);
    }
  }
  if (!out.requeued.empty()) t.notify(kQueueChannel, "");
  if (Status st = t.commit(); !st) return st;
  return out;
}

Result<int> SqlStore::collectJobs(double retention_seconds) {
  auto tx = begin(true);
  if (!tx) return tx.status();
  sql::Tx& t = **tx;
  auto old = t.exec("SELECT id FROM jobs WHERE state IN (3, 4, 5) AND finished_ms < sigparam_now_ms() - $1 "
                    "ORDER BY seq LIMIT 1000",
                    {static_cast<int64_t>(std::llround(retention_seconds * 1000))});
  if (!old) return old.status();
  if (old->empty()) return 0;
  std::vector<Value> ids;
  for (auto const& r : *old) ids.emplace_back(r.str(0));
  std::string in = sql::placeholders(1, ids.size());
  in.insert(in.begin(), '(');
  in += ')';
  for (char const* table : {"attempts", "job_blobs"})
    if (auto r = t.exec(std::string("DELETE FROM ") + table + " WHERE job_id IN " + in, ids); !r) return r.status();
  if (auto r = t.exec("DELETE FROM jobs WHERE id IN " + in, ids); !r) return r.status();
  if (Status st = t.commit(); !st) return st;
  return static_cast<int>(ids.size());
}

Result<QueueStats> SqlStore::queueStats() {
  auto tx = begin(false);
  if (!tx) return tx.status();
  auto r = (**tx).exec("SELECT state, COUNT(*) FROM jobs WHERE state IN (1, 2) GROUP BY state");
  if (!r) return r.status();
  QueueStats s;
  for (auto const& row : *r) (row.i64(0) == 1 ? s.queued : s.running) = row.i64(1);
  return s;
}

// ------------------------------------------------------------------------------------ blobs

std::string SqlStore::ownerKey(std::string const& owner) { return wire::sha256Hex(owner).substr(0, 16); }

Result<std::optional<uint64_t>> SqlStore::size(std::string const& sha, Caller const& caller) {
  auto tx = begin(false);
  if (!tx) return tx.status();
  auto r = (**tx).exec(
      "SELECT size FROM blobs b WHERE sha256 = $1 AND ($3 = 1 OR EXISTS (SELECT 1 FROM blob_owners o WHERE "
      "o.sha256 = b.sha256 AND o.owner = $2))",
      {sha, caller.id, int64_t{caller.admin ? 1 : 0}});
  if (!r) return r.status();
  if (r->empty()) return std::optional<uint64_t>();
  return std::optional<uint64_t>(static_cast<uint64_t>(r->front().i64(0)));
}

Result<std::string> SqlStore::read(std::string const& sha, uint64_t offset, uint64_t max_bytes) {
  if (Status st = ready(); !st) return st;
  return bytes_->read(sha, offset, max_bytes);
}

Status SqlStore::publish(BlobBytes::Staging& staging, std::string const& owner, std::string const& sha,
                         uint64_t size) {
  if (Status st = staging.verify(); !st) return st;
  auto tx = begin(true);
  if (!tx) return tx.status();
  sql::Tx& t = **tx;
  // A blob's row and bytes appear together and the collector cannot remove them in between.
  if (Status st = t.lock("blob:" + sha); !st) return st;
  if (Status st = staging.publish(t); !st) return st;
  auto r = t.exec("INSERT INTO blobs(sha256, size, created_ms) VALUES ($1, $2, sigparam_now_ms()) ON CONFLICT DO NOTHING",
                  {sha, static_cast<int64_t>(size)});
  if (!r) return r.status();
  r = t.exec(
      "INSERT INTO blob_owners(owner, sha256, last_used_ms) VALUES ($1, $2, sigparam_now_ms()) ON CONFLICT(owner, "
      "sha256) DO UPDATE SET last_used_ms = excluded.last_used_ms",
      {owner, sha});
  if (!r) return r.status();
  return t.commit();
}

Result<std::string> SqlStore::put(std::string const& owner, std::string const& bytes) {
  if (Status st = ready(); !st) return st;
  std::string sha = wire::sha256Hex(bytes);
  auto staging = bytes_->stageBytes(sha, bytes);
  if (!staging) return staging.status();
  if (Status st = publish(**staging, owner, sha, bytes.size()); !st) return st;
  return sha;
}

Result<uint64_t> SqlStore::partialSize(std::string const& owner, std::string const& sha) {
  if (Status st = ready(); !st) return st;
  return bytes_->staged(ownerKey(owner), sha);
}

// The checks of an upload stream that do not depend on where the bytes go.
class SqlStore::Upload final : public BlobUpload {
 public:
  Upload(SqlStore& store, std::unique_ptr<BlobBytes::Staging> staging, std::string owner, std::string sha,
         uint64_t size)
      : store_(store), staging_(std::move(staging)), owner_(std::move(owner)), sha_(std::move(sha)), size_(size) {}
  Status append(std::string const& data) override {
    if (staging_->received() + data.size() > size_)
      return invalidArgument("chunk: upload exceeds its declared header.size of " + std::to_string(size_) + " bytes");
    return staging_->append(data);
  }
  uint64_t received() const override { return staging_->received(); }
  Status finish() override {
    if (staging_->received() != size_)
      return invalidArgument("chunk: stream ended after " + std::to_string(staging_->received()) +
                             " bytes but header.size declared " + std::to_string(size_));
    return store_.publish(*staging_, owner_, sha_, size_);
  }

 private:
  SqlStore& store_;
  std::unique_ptr<BlobBytes::Staging> staging_;
  std::string owner_, sha_;
  uint64_t size_;
};

Result<std::unique_ptr<BlobUpload>> SqlStore::beginUpload(std::string const& owner, std::string const& sha,
                                                          uint64_t size, uint64_t offset) {
  if (Status st = ready(); !st) return st;
  if (offset > size)
    return invalidArgument("header.offset: " + std::to_string(offset) + " exceeds header.size " + std::to_string(size));
  auto staging = bytes_->stage(ownerKey(owner), sha, offset);
  if (!staging) return staging.status();
  return std::unique_ptr<BlobUpload>(new Upload(*this, std::move(*staging), owner, sha, size));
}

Result<BlobsCollected> SqlStore::collectBlobs(double retention_seconds) {
  BlobsCollected out;
  int64_t retention_ms = static_cast<int64_t>(std::llround(retention_seconds * 1000));
  auto tx = begin(true);
  if (!tx) return tx.status();
  sql::Tx& t = **tx;
  // An identity's hold on a blob that none of its jobs uses and that it has not used for that long.
  auto holds = t.exec(
      "DELETE FROM blob_owners WHERE last_used_ms < sigparam_now_ms() - $1 AND NOT EXISTS (SELECT 1 FROM job_blobs "
      "jb JOIN jobs j ON j.id = jb.job_id WHERE jb.sha256 = blob_owners.sha256 AND j.client_id = blob_owners.owner)",
      {retention_ms});
  if (!holds) return holds.status();
  // Blobs nobody holds and no job uses: their rows and bytes go together.
  auto gone = t.exec(
      "SELECT sha256, size FROM blobs b WHERE NOT EXISTS (SELECT 1 FROM blob_owners o WHERE o.sha256 = b.sha256) "
      "AND NOT EXISTS (SELECT 1 FROM job_blobs jb WHERE jb.sha256 = b.sha256) LIMIT 1000");
  if (!gone) return gone.status();
  for (auto const& row : *gone) {
    std::string sha = row.str(0);
    if (Status st = t.lock("blob:" + sha); !st) return st;
    auto del = t.exec("DELETE FROM blobs WHERE sha256 = $1 AND NOT EXISTS (SELECT 1 FROM blob_owners o WHERE "
                      "o.sha256 = $1) RETURNING size",
                      {sha});
    if (!del) return del.status();
    if (del->empty()) continue;
    if (Status st = bytes_->remove(t, sha); !st) return st;
    ++out.blobs;
    out.bytes += static_cast<uint64_t>(row.i64(1));
  }
  if (Status st = t.commit(); !st) return st;
  auto stale = bytes_->removeStale(retention_seconds);
  if (!stale) return stale.status();
  out.uploads = stale->first;
  out.bytes += stale->second;
  return out;
}

}  // namespace sigparam::server
