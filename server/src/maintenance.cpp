#include "maintenance.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>

namespace sigparam::server {

void Maintenance::start() {
  check();
  thread_ = std::thread([this] { loop(); });
}

void Maintenance::poke() {
  {
    std::lock_guard lock(mu_);
    poked_ = true;
  }
  cv_.notify_all();
}

void Maintenance::stop() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void Maintenance::check() {
  Status st = jobs_.ping();  // opens the store (the migrations) first when it is not open yet
  if (st && !notifications_) {
    jobs_.startNotifications();
    notifications_ = true;
  }
  bool was = state_.store_ready;
  state_.store_ready = st.isOk();
  if (st && !was) runner_.wake();
  bool ready = st && !state_.draining;
  if (reported_ != static_cast<int>(ready)) {
    if (!st) spdlog::warn("not ready: the job store {} does not answer: {}", jobs_.describe(), st.toString());
    else if (ready) spdlog::info("ready: the job store {} answers", jobs_.describe());
    else spdlog::info("not ready: draining");
    reported_ = ready;
    metrics_.setReady(ready);
    on_ready_(ready);
  }
}

void Maintenance::loop() {
  using Clock = std::chrono::steady_clock;
  auto seconds = [](double s) { return std::chrono::milliseconds(static_cast<int64_t>(s * 1000)); };
  auto next_reap = Clock::now(), next_collect = Clock::now() + seconds(cfg_.collect_seconds);
  for (;;) {
    auto now = Clock::now();
    if (state_.store_ready && now >= next_reap) {
      next_reap = now + seconds(cfg_.reaper_seconds);
      auto r = jobs_.reap(runner_.retryPolicy());
      if (!r) {
        spdlog::warn("reaper: {}", r.status().toString());
      } else {
        for (auto const& id : r->requeued) spdlog::warn("job={} lease expired: queued again", id);
        for (auto const& id : r->failed) spdlog::warn("job={} lease expired after its last attempt: it ended", id);
        metrics_.leasesExpired(static_cast<double>(r->requeued.size() + r->failed.size()));
      }
    }
    if (state_.store_ready && now >= next_collect) {
      next_collect = now + seconds(cfg_.collect_seconds);
      auto j = jobs_.collectJobs(cfg_.job_retention_seconds);
      auto b = j ? blobs_.collectBlobs(cfg_.blob_retention_seconds) : Result<BlobsCollected>(j.status());
      if (!b) {
        spdlog::warn("collector: {}", b.status().toString());
      } else if (*j > 0 || b->blobs > 0 || b->uploads > 0) {
        spdlog::info("collector: {} finished job(s), {} blob(s), {} partial upload(s) deleted ({} bytes)", *j,
                     b->blobs, b->uploads, b->bytes);
        metrics_.collected(static_cast<double>(b->bytes));
      }
    }
    if (state_.store_ready)
      if (auto q = jobs_.queueStats(); q) metrics_.setQueueDepth(static_cast<double>(q->queued));
    auto wake = std::min({next_reap, next_collect, Clock::now() + seconds(cfg_.store_check_seconds)});
    {
      std::unique_lock lock(mu_);
      cv_.wait_until(lock, wake, [this] { return stop_ || poked_; });
      poked_ = false;
      if (stop_) return;
    }
    check();
  }
}

}  // namespace sigparam::server
