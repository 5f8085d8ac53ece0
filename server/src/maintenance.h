// The maintenance thread of every replica: readiness (the store is opened — schema migrations
// included — and pinged every --store-check-seconds; readiness is NOT_SERVING while it fails or the
// service drains, and comes back by itself), the reaper (every --reaper-seconds: expired leases
// back to the queue, or FAILED after the last attempt), the collector (every --collect-seconds:
// finished jobs past --job-retention-seconds, blobs nobody uses past --blob-retention-seconds, idle
// partial uploads) and the queue gauges of the whole store.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

#include "blob_store.h"
#include "job_service.h"
#include "job_store.h"
#include "metrics.h"
#include "runner.h"

namespace sigparam::server {

class Maintenance {
 public:
  // on_ready(ready) is called on every change of readiness (first with the first check's verdict).
  Maintenance(ServiceConfig const& cfg, JobStore& jobs, BlobStore& blobs, Runner& runner, Metrics& metrics,
              ServiceState& state, std::function<void(bool)> on_ready)
      : cfg_(cfg), jobs_(jobs), blobs_(blobs), runner_(runner), metrics_(metrics), state_(state),
        on_ready_(std::move(on_ready)) {}
  ~Maintenance() { stop(); }
  void start();
  // Re-checks readiness at once (after the service starts to drain).
  void poke();
  void stop();

 private:
  void loop();
  void check();

  ServiceConfig const& cfg_;
  JobStore& jobs_;
  BlobStore& blobs_;
  Runner& runner_;
  Metrics& metrics_;
  ServiceState& state_;
  std::function<void(bool)> on_ready_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false, poked_ = false;
  int reported_ = -1;  // readiness last reported: -1 none yet
  bool notifications_ = false;
  std::thread thread_;
};

}  // namespace sigparam::server
