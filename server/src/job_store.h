// JobStore: durable job records. The server's only implementation is SqliteJobStore (an embedded
// database, so one server needs nothing else); the interface exists so a shared PostgreSQL store
// (claiming queued jobs with FOR UPDATE SKIP LOCKED) can let many replicas share one queue later.
// That store is NOT implemented.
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

struct ArtifactRecord {
  std::string name;     // "result.glb", "texture.png", "report.json"
  std::string blob_id;  // sha256 in the blob store
  uint64_t size = 0;
};

struct JobRecord {
  int64_t seq = 0;  // assigned by the store on insert; orders ListJobs
  std::string id;
  std::string client_id;
  std::string request_id;
  JobState state = JobState::kQueued;
  std::string mesh_blob_id, mesh_name, signal_blob_id, signal_name;
  BakeOptions options;
  Progress progress;
  int attempt = 0;
  bool cancel_requested = false;
  std::string error_code;  // StatusCode name; empty when no error
  std::string error_message;
  int64_t created_ms = 0, started_ms = 0, finished_ms = 0;
  std::vector<ArtifactRecord> artifacts;
};

struct JobPage {
  std::vector<JobRecord> jobs;
  int64_t next_before_seq = 0;  // 0 = no more
};

class JobStore {
 public:
  virtual ~JobStore() = default;
  // Inserts a new job, setting rec.seq. kFailedPrecondition if (client_id, request_id) exists.
  virtual Status insert(JobRecord& rec) = 0;
  // Replaces the record with the same id.
  virtual Status update(JobRecord const& rec) = 0;
  virtual Result<std::optional<JobRecord>> get(std::string const& id) = 0;
  virtual Result<std::optional<JobRecord>> findByRequestId(std::string const& client_id,
                                                           std::string const& request_id) = 0;
  // Newest first; jobs with seq < before_seq (0 = from the newest).
  virtual Result<JobPage> list(int page_size, int64_t before_seq) = 0;
  // QUEUED and RUNNING jobs, oldest first (for recovery after a restart).
  virtual Result<std::vector<JobRecord>> listUnfinished() = 0;
};

// SQLite (WAL, synchronous=FULL) in one file; one table `jobs`.
Result<std::unique_ptr<JobStore>> openSqliteJobStore(std::string const& path);

}  // namespace sigparam::server
