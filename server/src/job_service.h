// The service layer: everything the RPC handlers forward to. It never sees gRPC or protobuf types and
// returns sigparam::Status. Jobs run on the service's own worker threads (never on gRPC threads),
// fed by a bounded queue; records live in a JobStore, bytes in a BlobStore.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "blob_store.h"
#include "job_store.h"
#include "metrics.h"
#include "sigparam/pipeline/bake.h"

namespace sigparam::server {

struct ServiceConfig {
  uint64_t max_blob_bytes = 256ull << 20;  // --max-blob-bytes [256 MiB]
  int64_t max_faces = 2'000'000;           // --max-faces [2000000]
  int max_texture_size = 8192;             // --max-texture-size [8192]
  double max_job_seconds = 1800;           // --max-job-seconds [1800]; 0 = no limit
  int queue_size = 64;                     // --queue-size [64] queued (not yet running) jobs
  int max_jobs_per_client = 16;            // --max-jobs-per-client [16] queued + running; 0 = no limit
  int workers = 1;                         // --workers [1]
  int threads_per_job = 0;                 // --threads-per-job [0: cores / workers, at least 1]
  int max_attempts = 3;                    // --max-attempts [3] runs of one job across restarts
  double heartbeat_seconds = 5;            // --heartbeat-seconds [5] WatchJob heartbeat period
  double progress_persist_seconds = 1;     // progress is written to the store at most this often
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

struct JobSnapshot {
  JobRecord record;
  uint64_t version = 0;  // grows with every change seen by this process
};

struct SubmitOutcome {
  JobSnapshot job;
  bool deduplicated = false;
};

struct ListResult {
  std::vector<JobSnapshot> jobs;
  std::string next_page_token;
};

struct UploadHeaderParams {
  uint64_t size = 0;
  std::string sha256;
  uint64_t offset = 0;
};

struct UploadDone {
  std::string blob_id;
  uint64_t size = 0;
  bool already_present = false;
};

// The threads a job runs on: cfg.threads_per_job, or (0) the hardware threads divided among the
// workers, at least 1.
int threadsPerJob(ServiceConfig const& cfg);

// Checks options against the server limits and fills in defaults (threads: 0 = threadsPerJob, a
// larger request is capped to it); INVALID_ARGUMENT names the field.
Result<BakeOptions> resolveOptions(SubmitOptions const& in, ServiceConfig const& cfg);

class JobService {
 public:
  // The workers run each job with the core's sigparam::bake.
  JobService(ServiceConfig cfg, JobStore& store, BlobStore& blobs, Metrics& metrics);
  ~JobService();

  // Recovers unfinished jobs from the store (re-queues them, or fails those out of attempts) and
  // starts the workers and the heartbeat thread.
  Status start();
  // Refuses new uploads and submissions (UNAVAILABLE) and stops dispatching queued jobs.
  void beginDrain();
  bool draining() const { return draining_; }
  // Waits up to grace_seconds for running jobs; then asks the rest to stop (they go back to QUEUED in
  // the store and run again after a restart). Returns when no job runs.
  void drain(double grace_seconds);
  // Stops all threads (after drain).
  void stop();

  // Uploads. An UploadStream is driven by the RPC layer: begin, append*, finish.
  class UploadStream {
   public:
    explicit UploadStream(JobService& svc) : svc_(svc) {}
    Result<std::optional<UploadDone>> begin(UploadHeaderParams const& h);  // value = already present
    Status append(std::string const& chunk, bool is_last_hint);
    Result<UploadDone> finish();
    bool begun() const { return begun_; }
    // Closes the upload (what arrived stays on disk for a resume) and releases its claim on the
    // blob, so a resume sent right after this stream's status finds it. Idempotent.
    void release() { upload_.reset(); }

   private:
    JobService& svc_;
    bool begun_ = false;
    bool short_chunk_seen_ = false;
    UploadHeaderParams header_;
    std::unique_ptr<BlobStore::Upload> upload_;
  };
  struct UploadState {
    uint64_t received_bytes = 0;
    bool complete = false;
  };
  Result<UploadState> queryUpload(std::string const& sha256) const;

  Result<SubmitOutcome> submit(SubmitParams const& p, std::string const& client_id);
  Result<JobSnapshot> get(std::string const& id) const;
  Result<ListResult> list(int page_size, std::string const& page_token) const;
  Result<JobSnapshot> cancel(std::string const& id);
  struct ArtifactRef {
    std::string blob_id;
    uint64_t size = 0;
  };
  Result<ArtifactRef> artifact(std::string const& job_id, std::string const& name) const;
  Result<std::string> readBlobRange(std::string const& blob_id, uint64_t offset, uint64_t n) const;

  // Watchers: fn(heartbeat) is called after every change of the job and on every heartbeat tick.
  // It runs on a worker or the heartbeat thread and must not block or call subscribe/unsubscribe.
  // After unsubscribe returns, fn is not running and will not be called again.
  using WatchFn = std::function<void(bool heartbeat)>;
  uint64_t subscribe(std::string const& job_id, WatchFn fn);
  void unsubscribe(uint64_t token);

  ServiceConfig const& config() const { return cfg_; }
  Metrics& metrics() { return metrics_; }

  static constexpr uint64_t kMinChunk = 64 * 1024;
  static constexpr uint64_t kMaxChunk = 1024 * 1024;

 private:
  struct Active {
    JobRecord rec;
    uint64_t version = 1;
    std::atomic<bool> cancel{false};
  };

  void workerLoop(int index);
  void runJob(std::shared_ptr<Active> const& job);
  void heartbeatLoop();
  void notify(std::string const& id, bool heartbeat);
  void persist(JobRecord const& rec);
  void updateGauges();  // needs mu_
  Status validateMesh(std::string const& field, std::string const& blob_id, std::string const& name,
                      BakeOptions const& options) const;

  ServiceConfig cfg_;
  JobStore& store_;
  BlobStore& blobs_;
  Metrics& metrics_;

  mutable std::mutex mu_;  // guards active_, queue_, running_, stop_
  std::condition_variable cv_;
  std::unordered_map<std::string, std::shared_ptr<Active>> active_;  // queued and running jobs
  std::deque<std::string> queue_;
  int running_ = 0;
  bool stop_ = false;
  std::atomic<bool> draining_{false};
  std::atomic<bool> abort_running_{false};
  std::mutex submit_mu_;  // serializes the dedup check + insert of SubmitJob
  std::vector<std::thread> workers_;
  std::thread heartbeat_;
  std::condition_variable hb_cv_;

  std::mutex watch_mu_;  // guards watchers_; held while calling WatchFn
  uint64_t next_token_ = 1;
  std::map<uint64_t, std::pair<std::string, WatchFn>> watchers_;
  std::unordered_multimap<std::string, uint64_t> watchers_by_job_;
};

int64_t nowMs();

}  // namespace sigparam::server
