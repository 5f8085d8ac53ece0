// The threads that run the RPCs' store and blob calls, so that gRPC's own threads only move
// messages (and keep answering health checks and new connections under load).
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace sigparam::server {

class IoPool {
 public:
  explicit IoPool(int threads);
  ~IoPool();  // runs what was posted, then joins
  void post(std::function<void()> task);

 private:
  void loop();
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace sigparam::server
