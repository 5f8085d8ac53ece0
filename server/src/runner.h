// The runner: this replica's share of the queue. Its --workers threads (never gRPC threads, niced
// by --worker-nice so that RPCs and health checks keep the CPU they need) claim jobs from the store,
// bake them with core's sigparam::bake and hand the result back under the lease they hold. A lease
// thread renews the leases (every third of --lease-seconds), writes progress (at most every
// progress_seconds, and at once on a stage change) and stops a bake whose lease is gone: re-queued
// by a reaper because this replica lost the database for longer than the lease, or its job was
// cancelled on any replica (the bake's ProgressCallback then returns false and core's stages
// return kCancelled). No transaction or connection is held through a bake.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "blob_store.h"
#include "job_service.h"
#include "job_store.h"
#include "metrics.h"

namespace sigparam::server {

class Runner final : public StoreListener {
 public:
  Runner(ServiceConfig const& cfg, JobStore& jobs, BlobStore& blobs, Metrics& metrics, ServiceState& state);
  ~Runner() override;

  // Starts the workers and the lease thread; workers claim while the store is ready and the
  // service does not drain.
  void start();
  // No new claims (state.draining is set by the caller).
  void wake();
  // Waits up to grace_seconds for the running bakes; then stops the rest and gives them back to the
  // queue (another replica, or this one after a restart, runs them again). Returns when none runs.
  void drain(double grace_seconds);
  void stop();
  int running() const;

  RetryPolicy retryPolicy() const {
    return {cfg_.max_attempts, cfg_.retry_backoff_seconds, cfg_.max_retry_backoff_seconds};
  }

  // StoreListener: a cancel of a job running here, new claimable jobs, missed notifications.
  void jobChanged(std::string const& id, uint64_t version, bool cancel_requested) override;
  void queueChanged() override { wake(); }
  void resync() override;

 private:
  using Clock = std::chrono::steady_clock;
  struct Run {
    Lease lease;
    std::string owner;
    std::atomic<bool> cancel{false}, lost{false}, abort{false};
    std::mutex mu;  // guards the fields below
    Progress latest;
    bool dirty = false;
    std::string saved_stage;
    Clock::time_point renewed, saved;  // the store last confirmed the lease / took the progress
    std::string lost_reason;
  };

  void workerLoop(int index);
  void runJob(JobRecord rec, std::shared_ptr<Run> const& run, int worker);
  void leaseLoop();
  void markLost(Run& run, std::string const& why);
  // The bytes of an input blob (field: "mesh_blob_id", "signal_blob_id").
  Status readInput(Run& run, std::string const& field, std::string const& blob_id, std::string* bytes);
  // Repeats op while it fails for want of the database and the run still holds its lease.
  Status whileHeld(Run& run, std::function<Status()> const& op);
  void updateGauge();  // needs mu_

  ServiceConfig const& cfg_;
  JobStore& jobs_;
  BlobStore& blobs_;
  Metrics& metrics_;
  ServiceState& state_;

  mutable std::mutex mu_;  // guards runs_, claiming_, wake_, stop_, force_renew_
  std::condition_variable cv_;        // workers: wake_, stop_, runs_ emptied
  std::condition_variable lease_cv_;  // the lease thread: a stage change, resync, stop
  std::map<std::string, std::shared_ptr<Run>> runs_;  // the jobs running here, by id
  int claiming_ = 0;  // claims in flight
  uint64_t wake_ = 0;
  bool stop_ = false;
  std::atomic<bool> stopping_{false};  // stop_, for the bakes' callbacks
  bool force_renew_ = false;
  std::vector<std::thread> workers_;
  std::thread lease_thread_;
};

}  // namespace sigparam::server
