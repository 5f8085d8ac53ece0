#include "sigparam/util/parallel.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

namespace sigparam {

int resolveThreads(int threads) {
  if (threads > 0) return threads;
  unsigned const h = std::thread::hardware_concurrency();
  return h > 0 ? static_cast<int>(h) : 1;
}

bool parallelFor(int64_t num_chunks, int threads, std::function<void(int64_t)> const& work,
                 std::function<bool(double)> const& progress) {
  if (num_chunks <= 0) return true;
  std::atomic<int64_t> next{0};
  std::atomic<int64_t> done{0};
  std::atomic<bool> stop{false};
  int const n = static_cast<int>(std::min<int64_t>(resolveThreads(threads), num_chunks));
  std::mutex mu;
  std::condition_variable cv;
  int running = n - 1;  // helper threads still working, guarded by mu
  auto take = [&]() -> int64_t {
    if (stop.load(std::memory_order_relaxed)) return -1;
    int64_t const c = next.fetch_add(1);
    return c < num_chunks ? c : -1;
  };
  auto helper = [&] {
    for (int64_t c; (c = take()) >= 0;) {
      work(c);
      done.fetch_add(1);
      if (progress) cv.notify_one();
    }
    std::lock_guard lock(mu);
    --running;
    cv.notify_one();
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(n - 1));
  for (int t = 1; t < n; ++t) pool.emplace_back(helper);
  bool ok = true;
  auto tell = [&] {
    if (ok && progress && !progress(double(done.load()) / double(num_chunks))) {
      ok = false;
      stop.store(true);
    }
  };
  for (int64_t c; (c = take()) >= 0;) {
    work(c);
    done.fetch_add(1);
    tell();
  }
  // No chunk left to take: the calling thread keeps reporting (and so keeps a stop request
  // effective) while the helpers finish theirs.
  {
    std::unique_lock lock(mu);
    while (running > 0) {
      int64_t const before = done.load();
      cv.wait_for(lock, std::chrono::milliseconds(50));
      if (progress && done.load() != before) {
        lock.unlock();
        tell();
        lock.lock();
      }
    }
  }
  for (auto& th : pool) th.join();
  if (ok && done.load() == num_chunks) tell();  // the final 1.0 when the caller ran no last chunk
  return ok;
}

}  // namespace sigparam
