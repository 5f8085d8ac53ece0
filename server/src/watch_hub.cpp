#include "watch_hub.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <vector>

namespace sigparam::server {

void WatchHub::start() { thread_ = std::thread([this] { loop(); }); }

void WatchHub::stop() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

uint64_t WatchHub::subscribe(JobRecord const& first, Fn fn) {
  std::lock_guard lock(mu_);
  uint64_t t = next_token_++;
  subscribers_[t] = {first.id, std::move(fn)};
  auto [it, inserted] = watched_.try_emplace(first.id);
  if (inserted || it->second.last.version < first.version) it->second.last = first;
  it->second.subscribers.insert(t);
  // It may have changed between the subscriber's read and now.
  it->second.dirty = true;
  cv_.notify_all();
  return t;
}

void WatchHub::unsubscribe(uint64_t token) {
  std::lock_guard calls(call_mu_);
  std::lock_guard lock(mu_);
  auto it = subscribers_.find(token);
  if (it == subscribers_.end()) return;
  auto w = watched_.find(it->second.first);
  if (w != watched_.end()) {
    w->second.subscribers.erase(token);
    if (w->second.subscribers.empty()) watched_.erase(w);
  }
  subscribers_.erase(it);
}

void WatchHub::closeAll() {
  closing_ = true;
  std::lock_guard calls(call_mu_);
  std::vector<std::pair<Fn*, JobRecord>> todo;
  {
    std::lock_guard lock(mu_);
    for (auto& [id, w] : watched_)
      for (uint64_t t : w.subscribers) todo.emplace_back(&subscribers_[t].second, w.last);
  }
  for (auto& [fn, job] : todo) (*fn)(job, true);
}

void WatchHub::jobChanged(std::string const& id, uint64_t version, bool) {
  std::lock_guard lock(mu_);
  auto it = watched_.find(id);
  if (it == watched_.end() || version <= it->second.last.version) return;
  it->second.dirty = true;
  cv_.notify_all();
}

void WatchHub::resync() {
  std::lock_guard lock(mu_);
  for (auto& [id, w] : watched_) w.dirty = true;
  cv_.notify_all();
}

void WatchHub::loop() {
  Caller hub{"watch-hub", true};  // subscribers were checked when they subscribed
  auto period = std::chrono::milliseconds(static_cast<int64_t>(heartbeat_seconds_ * 1000));
  auto next_beat = std::chrono::steady_clock::now() + period;
  for (;;) {
    std::vector<std::string> dirty;
    bool beat = false;
    {
      std::unique_lock lock(mu_);
      cv_.wait_until(lock, next_beat, [&] {
        if (stop_) return true;
        for (auto& [id, w] : watched_)
          if (w.dirty) return true;
        return false;
      });
      if (stop_) return;
      if (std::chrono::steady_clock::now() >= next_beat) {
        beat = true;
        next_beat = std::chrono::steady_clock::now() + period;
      }
      for (auto& [id, w] : watched_)
        if (w.dirty || beat) {
          dirty.push_back(id);
          w.dirty = false;
        }
    }
    // Read outside the lock; a read that fails (the store is away) leaves the last record.
    std::vector<std::pair<std::string, JobRecord>> fresh;
    for (auto const& id : dirty) {
      auto r = jobs_.get(id, hub);
      if (r && *r) fresh.emplace_back(id, std::move(**r));
      else if (!r) spdlog::debug("watch: cannot read job={}: {}", id, r.status().toString());
    }
    // Subscribers cannot go away while call_mu_ is held (unsubscribe takes it first).
    std::lock_guard calls(call_mu_);
    struct Call {
      Fn* fn;
      JobRecord job;
      bool heartbeat;
    };
    std::vector<Call> todo;
    {
      std::lock_guard lock(mu_);
      std::set<std::string> changed;
      for (auto& [id, rec] : fresh) {
        auto it = watched_.find(id);
        if (it == watched_.end() || rec.version <= it->second.last.version) continue;
        it->second.last = std::move(rec);
        changed.insert(id);
        for (uint64_t t : it->second.subscribers) todo.push_back({&subscribers_[t].second, it->second.last, false});
      }
      if (beat)
        for (auto& [id, w] : watched_)
          if (!changed.count(id))
            for (uint64_t t : w.subscribers) todo.push_back({&subscribers_[t].second, w.last, true});
    }
    for (auto& c : todo) (*c.fn)(c.job, c.heartbeat);
  }
}

}  // namespace sigparam::server
