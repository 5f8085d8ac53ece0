// JobStore: the durable job records and the queue every replica of a farm serves. The service
// sees only this interface (and blob_store.h's BlobStore). Its implementation, SqlStore
// (sql_store.h), is written once over a database driver (sql.h): SQLite for one node
// (`--store sqlite`, the default: jobs.sqlite in --data-dir) and PostgreSQL for a farm
// (`--store postgres://...`), so both stores have the same semantics by construction and one test
// suite (tests/server/store_test.cpp) runs against both.
//
// The queue: a replica claims the oldest claimable QUEUED job (FOR UPDATE SKIP LOCKED on
// PostgreSQL), commits at once and holds a lease on it, timed by the database's clock, that it
// renews while the bake runs; no transaction or connection is held through a bake. A lease that
// expires (its replica stopped or lost the database) is re-queued by the reaper of any replica with
// the attempt counted and a backoff with jitter, or the job ends FAILED after the maximum attempts
// carrying each attempt's error. A result is accepted only from the lease's holder and attempt.
// Jobs belong to the identity that created them: another identity sees NOT_FOUND; an admin sees all.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sigparam/pipeline/bake_types.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam::server {

enum class JobState { kQueued = 1, kRunning = 2, kSucceeded = 3, kFailed = 4, kCancelled = 5 };

// "QUEUED", "RUNNING", ...: the names of sigparam.v1.JobState (sigparam/wire/job_state.h).
char const* jobStateName(JobState s);
inline bool isTerminal(JobState s) {
  return s == JobState::kSucceeded || s == JobState::kFailed || s == JobState::kCancelled;
}

// Who asks: the identity that owns what it creates, and whether it may see everything.
struct Caller {
  std::string id;      // "token:<12 hex of sha256(token)>", "mtls:<subject>", or "ip:<peer ip>"
  bool admin = false;  // sees and acts on every identity's jobs and blobs
};

struct ArtifactRecord {
  std::string name;     // "result.glb", "texture.png", "report.json"
  std::string blob_id;  // sha256 in the blob store
  uint64_t size = 0;
};

// One run of a job: the lease a replica held for it and how it ended.
struct AttemptRecord {
  int attempt = 0;      // 1, 2, ...
  std::string replica;  // --replica-id of the replica that ran it
  int64_t started_ms = 0, ended_ms = 0;  // ended_ms 0 while it runs
  // "" while it runs; "SUCCEEDED", "FAILED", "CANCELLED"; "LEASE_EXPIRED" (the replica stopped
  // renewing: it died or lost the database); "INTERRUPTED" (the replica shut down).
  std::string outcome;
  std::string error_code, error_message;
};

struct JobRecord {
  int64_t seq = 0;  // assigned by the store on insert; orders ListJobs and the queue
  std::string id;
  std::string owner;  // the Caller id that submitted it
  std::string request_id;
  JobState state = JobState::kQueued;
  std::string mesh_blob_id, mesh_name, signal_blob_id, signal_name;
  BakeOptions options;
  Progress progress;
  int attempt = 0;  // runs started
  bool cancel_requested = false;
  std::string error_code;  // StatusCode name; empty when no error
  std::string error_message;
  int64_t created_ms = 0, started_ms = 0, finished_ms = 0;  // the database's clock
  std::vector<ArtifactRecord> artifacts;
  uint64_t version = 0;       // grows with every change of the record, on any replica
  std::string lease_owner;    // the replica holding the lease while RUNNING, else ""
  std::vector<AttemptRecord> attempts;  // oldest first
};

struct JobPage {
  std::vector<JobRecord> jobs;
  int64_t next_before_seq = 0;  // 0 = no more
};

// Counted in the store at insert, so every replica enforces the same numbers.
struct SubmitLimits {
  int queue_size = 64;               // QUEUED jobs of the whole store; more is RESOURCE_EXHAUSTED
  int max_unfinished_per_owner = 16;  // QUEUED + RUNNING jobs of one identity; 0 = no limit
};

struct InsertResult {
  JobRecord job;
  bool deduplicated = false;  // (owner, request_id) existed: that job, nothing inserted
};

// A claimed run: the fencing token of every write about it.
struct Lease {
  std::string id;
  int attempt = 0;
};

struct Claimed {
  std::optional<JobRecord> job;  // RUNNING, leased to the claiming replica
  int64_t retry_in_ms = 0;       // without a job: when the next queued job becomes claimable (0 = none queued)
};

struct LeaseCheck {
  std::string id;
  bool held = false;  // false: the lease expired and was re-queued, or the job is no longer running
  bool cancel_requested = false;
};

struct Finish {
  JobState state = JobState::kSucceeded;  // kSucceeded, kFailed or kCancelled
  std::string error_code, error_message;
  std::vector<ArtifactRecord> artifacts;  // with kSucceeded
  Progress progress;                      // the last the bake reported
};

struct RetryPolicy {
  int max_attempts = 3;              // --max-attempts: runs before the job ends FAILED
  double backoff_seconds = 2;        // --retry-backoff-seconds: the first retry waits at most this
  double max_backoff_seconds = 60;   // the wait doubles per attempt up to this
};

struct Reaped {
  std::vector<std::string> requeued, failed;
};

struct QueueStats {
  int64_t queued = 0, running = 0;  // in the whole store
};

// Told about changes on every replica (PostgreSQL: LISTEN/NOTIFY; SQLite: in process). Called on a
// thread of the store after the change committed; implementations must not block.
class StoreListener {
 public:
  virtual ~StoreListener() = default;
  virtual void jobChanged(std::string const& id, uint64_t version, bool cancel_requested) = 0;
  // A job became claimable (submitted, released or re-queued).
  virtual void queueChanged() = 0;
  // Notifications may have been missed (the store reconnected): re-read what matters.
  virtual void resync() = 0;
};

class JobStore {
 public:
  virtual ~JobStore() = default;
  // "sqlite:PATH" or "postgres://HOST:PORT/DB".
  virtual std::string describe() const = 0;
  // OK when the database answers; UNAVAILABLE otherwise.
  virtual Status ping() = 0;
  // Listeners are added before startNotifications and live longer than the store's notifications.
  virtual void addListener(StoreListener* listener) = 0;
  virtual void startNotifications() = 0;
  virtual void stopNotifications() = 0;

  // Inserts rec (QUEUED) for rec.owner unless (owner, request_id) exists; assigns seq, version and
  // created_ms. RESOURCE_EXHAUSTED over `limits`. Marks the job's blobs as used by it.
  virtual Result<InsertResult> insert(JobRecord rec, SubmitLimits const& limits) = 0;
  // The job when the caller may see it (its owner, or an admin), else nullopt.
  virtual Result<std::optional<JobRecord>> get(std::string const& id, Caller const& caller) = 0;
  // The caller's jobs (an admin's: all), newest first; jobs with seq < before_seq (0 = newest).
  virtual Result<JobPage> list(Caller const& caller, int page_size, int64_t before_seq) = 0;
  // A QUEUED job becomes CANCELLED at once; a RUNNING one gets cancel_requested (its replica stops
  // it). NOT_FOUND when the caller cannot see it; FAILED_PRECONDITION when it already finished.
  virtual Result<JobRecord> cancel(std::string const& id, Caller const& caller) = 0;

  // Claims the oldest QUEUED job whose backoff has passed for `replica` with a lease of
  // lease_seconds (attempt + 1, a new attempt record) and commits.
  virtual Result<Claimed> claim(std::string const& replica, double lease_seconds) = 0;
  // Pushes the leases `replica` holds forward by lease_seconds from now (database clock).
  virtual Result<std::vector<LeaseCheck>> renew(std::string const& replica, std::vector<Lease> const& leases,
                                                double lease_seconds) = 0;
  // Records progress and renews the lease. FAILED_PRECONDITION when the lease is no longer held.
  virtual Status saveProgress(std::string const& replica, Lease const& lease, Progress const& p,
                              double lease_seconds) = 0;
  // Ends the run. FAILED_PRECONDITION (the result is rejected) unless `replica` still holds this
  // attempt's lease.
  virtual Status finish(std::string const& replica, Lease const& lease, Finish const& f) = 0;
  // Gives a run back (the replica shuts down): QUEUED at once, or FAILED after the last attempt.
  virtual Status release(std::string const& replica, Lease const& lease, std::string const& reason,
                         RetryPolicy const& policy) = 0;
  // Re-queues every RUNNING job whose lease expired (backoff with jitter) or fails it after the
  // last attempt. Safe on every replica at once.
  virtual Result<Reaped> reap(RetryPolicy const& policy) = 0;
  // Deletes jobs that finished more than retention_seconds ago; returns how many.
  virtual Result<int> collectJobs(double retention_seconds) = 0;
  virtual Result<QueueStats> queueStats() = 0;
};

}  // namespace sigparam::server
