// The job API the RPC handlers forward to: submit, get, list, cancel and the artifacts of a job,
// each a few store calls for one caller (never a bake, never a whole-mesh parse: those run on the
// Runner's workers). It never sees gRPC or protobuf types and returns sigparam::Status. The rest
// of the service: uploads.h (the upload path), runner.h (the queue's workers and leases),
// watch_hub.h (WatchJob across replicas), maintenance.h (readiness, reaper, collector).
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "blob_store.h"
#include "job_store.h"
#include "metrics.h"

namespace sigparam::server {

struct ServiceConfig {
  uint64_t max_blob_bytes = 256ull << 20;  // --max-blob-bytes [256 MiB]
  int64_t max_faces = 2'000'000;           // --max-faces [2000000]
  int max_texture_size = 8192;             // --max-texture-size [8192]
  double max_job_seconds = 1800;           // --max-job-seconds [1800]; 0 = no limit
  int queue_size = 64;                     // --queue-size [64] queued jobs of the whole store
  int max_jobs_per_client = 16;            // --max-jobs-per-client [16] queued + running per identity; 0 = no limit
  int workers = 1;                         // --workers [1]
  int64_t max_job_memory_mb = 0;           // --max-job-memory-mb [0: 80 % of the memory / workers]
  int threads_per_job = 0;                 // --threads-per-job [0: cores / workers, at least 1]
  int max_attempts = 3;                    // --max-attempts [3] runs of one job before it is FAILED
  double heartbeat_seconds = 5;            // --heartbeat-seconds [5] WatchJob heartbeat period
  std::string replica_id;                  // --replica-id [HOSTNAME-PID-RANDOM] the lease holder's name
  double lease_seconds = 30;               // --lease-seconds [30]; renewed every third of it
  double reaper_seconds = 5;               // --reaper-seconds [5] period of the expired-lease reaper
  double retry_backoff_seconds = 2;        // --retry-backoff-seconds [2] the first retry's wait (at most)
  double max_retry_backoff_seconds = 60;   // the retry wait doubles per attempt up to this [60]
  double progress_seconds = 0.5;           // progress reaches the store at most this often [0.5]
  double job_retention_seconds = 7 * 86400;   // --job-retention-seconds [604800] finished jobs are kept
  double blob_retention_seconds = 86400;      // --blob-retention-seconds [86400] unused blobs, idle uploads
  double collect_seconds = 300;            // --collect-seconds [300] period of the collector
  double store_check_seconds = 1;          // --store-check-seconds [1] readiness: the store is pinged
  int worker_nice = 10;                    // --worker-nice [10] bake threads yield the CPU to the RPCs
  int io_threads = 4;                      // --io-threads [4] threads that run the RPCs' store calls
};

// What every part of the service reads: whether it drains and whether the store answers.
struct ServiceState {
  std::atomic<bool> draining{false};
  std::atomic<bool> store_ready{false};
};

// Options as the client sent them: `bake` with the core defaults for unset fields
// (wire::fromProto), and the two limits whose absence means "the server's limit".
struct SubmitOptions {
  BakeOptions bake;
  std::optional<int64_t> max_faces;
  std::optional<int> max_size;
};

struct SubmitParams {
  std::string request_id;
  std::string mesh_blob_id, mesh_name, signal_blob_id, signal_name;
  SubmitOptions options;
};

struct ListResult {
  std::vector<JobRecord> jobs;
  std::string next_page_token;
};

// The threads a job runs on: cfg.threads_per_job, or (0) the hardware threads divided among the
// workers, at least 1.
int threadsPerJob(ServiceConfig const& cfg);

// The memory one job may use (BakeOptions::max_memory_bytes): cfg.max_job_memory_mb, or (0) 80 % of
// the memory this process may use (the machine's, or its cgroup's limit in a container) divided
// among the workers.
int64_t jobMemoryBytes(ServiceConfig const& cfg);

// Checks options against the server limits and fills in defaults (threads: 0 = threadsPerJob, a
// larger request is capped to it); INVALID_ARGUMENT names the field.
Result<BakeOptions> resolveOptions(SubmitOptions const& in, ServiceConfig const& cfg);

class JobService {
 public:
  JobService(ServiceConfig const& cfg, JobStore& jobs, BlobStore& blobs, Metrics& metrics, ServiceState& state)
      : cfg_(cfg), jobs_(jobs), blobs_(blobs), metrics_(metrics), state_(state) {}

  // Cheap checks only (options, limits, that the caller holds the blobs, a GLB's header); a mesh
  // that does not parse fails its job with INVALID_ARGUMENT when a worker loads it. Idempotent on
  // (caller, request_id) across replicas.
  Result<InsertResult> submit(SubmitParams const& p, Caller const& caller);
  Result<JobRecord> get(std::string const& id, Caller const& caller);
  Result<ListResult> list(Caller const& caller, int page_size, std::string const& page_token);
  Result<JobRecord> cancel(std::string const& id, Caller const& caller);
  struct ArtifactRef {
    std::string blob_id;
    uint64_t size = 0;
  };
  Result<ArtifactRef> artifact(std::string const& job_id, std::string const& name, Caller const& caller);
  Result<std::string> readBlobRange(std::string const& blob_id, uint64_t offset, uint64_t n);

  Metrics& metrics() { return metrics_; }

 private:
  Status checkBlob(std::string const& field, std::string const& blob_id, std::string const& name,
                   Caller const& caller);

  ServiceConfig const& cfg_;
  JobStore& jobs_;
  BlobStore& blobs_;
  Metrics& metrics_;
  ServiceState& state_;
};

int64_t nowMs();

}  // namespace sigparam::server
