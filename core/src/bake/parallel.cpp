#include "sigparam/bake/parallel.h"

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace sigparam {

bool parallelChunks(int64_t num_chunks, int threads, std::function<void(int64_t)> const& work,
                    std::function<bool(double)> const& progress) {
  std::atomic<int64_t> next{0};
  std::atomic<int64_t> done{0};
  std::atomic<bool> stop{false};
  auto worker = [&] {
    while (!stop.load(std::memory_order_relaxed)) {
      int64_t c = next.fetch_add(1);
      if (c >= num_chunks) break;
      work(c);
      done.fetch_add(1);
    }
  };
  int const n = static_cast<int>(std::max<int64_t>(1, std::min<int64_t>(threads, num_chunks)));
  std::vector<std::thread> pool;
  for (int t = 1; t < n; ++t) pool.emplace_back(worker);
  bool ok = true;
  while (!stop.load()) {
    int64_t c = next.fetch_add(1);
    if (c >= num_chunks) break;
    work(c);
    int64_t d = done.fetch_add(1) + 1;
    if (progress && !progress(double(d) / double(num_chunks))) {
      ok = false;
      stop.store(true);
    }
  }
  for (auto& th : pool) th.join();
  return ok;
}

}  // namespace sigparam
