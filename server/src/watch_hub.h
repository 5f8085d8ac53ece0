// The watch hub: WatchJob subscribers of this replica, fed from the store. A change of a watched job
// on any replica arrives as a store notification (PostgreSQL: NOTIFY; SQLite: in process); the hub
// reads the job once and hands the snapshot to every subscriber of it. Every --heartbeat-seconds it
// re-reads the watched jobs (covering a missed notification) and calls every subscriber with
// heartbeat = true. Store reads happen on the hub's own thread, never on a gRPC thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "job_store.h"

namespace sigparam::server {

class WatchHub final : public StoreListener {
 public:
  WatchHub(JobStore& jobs, double heartbeat_seconds) : jobs_(jobs), heartbeat_seconds_(heartbeat_seconds) {}
  ~WatchHub() override { stop(); }
  void start();
  void stop();

  // fn(job, heartbeat): after every change of the job (its latest record) and on every heartbeat
  // tick. It runs on the hub's thread and must not block or call subscribe/unsubscribe. After
  // unsubscribe returns, fn is not running and will not be called again.
  using Fn = std::function<void(JobRecord const& job, bool heartbeat)>;
  // `first`: the record the subscriber has already seen.
  uint64_t subscribe(JobRecord const& first, Fn fn);
  void unsubscribe(uint64_t token);

  // At shutdown, before the RPC server stops: from now on closing() is true, and every subscriber is
  // called once more (heartbeat = true) so that its stream can end instead of holding the shutdown.
  void closeAll();
  bool closing() const { return closing_; }

  void jobChanged(std::string const& id, uint64_t version, bool cancel_requested) override;
  void queueChanged() override {}
  void resync() override;

 private:
  struct Watched {
    JobRecord last;
    std::set<uint64_t> subscribers;
    bool dirty = false;
  };
  void loop();

  JobStore& jobs_;
  double heartbeat_seconds_;
  std::mutex mu_;  // guards everything below
  std::condition_variable cv_;
  std::map<std::string, Watched> watched_;
  std::map<uint64_t, std::pair<std::string, Fn>> subscribers_;
  uint64_t next_token_ = 1;
  bool stop_ = false;
  std::atomic<bool> closing_{false};
  std::mutex call_mu_;  // held while subscribers are called
  std::thread thread_;
};

}  // namespace sigparam::server
