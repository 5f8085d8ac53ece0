#include "sigparam/util/parallel.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include <pthread.h>

namespace sigparam {

int resolveThreads(int threads) {
  if (threads > 0) return threads;
  unsigned const h = std::thread::hardware_concurrency();
  return h > 0 ? static_cast<int>(h) : 1;
}

namespace {

// The threads a parallelFor started on this thread may use (0: as many as it is given): inside a
// chunk of a loop of n threads out of the t it was given, t / n (at least 1).
thread_local int t_thread_budget = 0;

// Sets t_thread_budget for the scope, restoring it after.
class ThreadBudget {
 public:
  explicit ThreadBudget(int budget) : saved_(t_thread_budget) { t_thread_budget = budget; }
  ~ThreadBudget() { t_thread_budget = saved_; }
  ThreadBudget(ThreadBudget const&) = delete;
  ThreadBudget& operator=(ThreadBudget const&) = delete;

 private:
  int saved_;
};

// While runBeside's side task runs, it holds one of the threads of the loops that main() starts on
// its thread: each such loop's last helper waits at this gate until the side task is done (or its
// loop has no chunk left), then takes chunks like the others. So the job runs the threads it was
// given, and none stays idle once the side task ends.
struct BesideGate {
  std::mutex mu;
  std::condition_variable cv;
  bool open = false;
  void release() {
    {
      std::lock_guard lock(mu);
      open = true;
    }
    cv.notify_all();
  }
  void poke() {  // a loop's chunks are all taken: its waiting helper need not wait any more
    { std::lock_guard lock(mu); }
    cv.notify_all();
  }
};
thread_local BesideGate* t_gate = nullptr;

// Spins until done() or about `micros` have passed; returns done(). Waiting on a condition variable
// costs a sleep and a wake-up of a few microseconds each on a virtual machine; the loops of a
// solve follow each other within microseconds, so a short spin catches most of them. The spin
// yields the core at each turn: a thread with work (the charts beside the tensors) takes it.
template <typename Done>
bool spinFor(int micros, Done&& done) {
  auto const until = std::chrono::steady_clock::now() + std::chrono::microseconds(micros);
  for (int i = 1;; ++i) {
    if (done()) return true;
    std::this_thread::yield();
    if ((i & 15) == 0 && std::chrono::steady_clock::now() >= until) return done();
  }
}
constexpr int kSpinMicros = 50;

// The threads that run parallelFor's helpers: kept waiting between loops instead of started and
// joined by each one (a thread's start and join cost about 50 us on the 2-core VM of
// docs/BENCHMARKS.md, and a conjugate-gradient solve runs hundreds of loops). A task never waits
// for a thread: when every thread is busy or spoken for, run() starts one more, so a loop inside a
// helper's chunk gets its helpers like any other (the threads at work are still those the budgets
// above allow; the pool only keeps the idle ones). Never destroyed: threads waiting at exit are
// left alone.
class HelperPool {
 public:
  static HelperPool& get() {
    static HelperPool* const pool = [] {
      // A child process of fork() has none of the threads: it starts an empty pool.
      pthread_atfork(nullptr, nullptr, [] { current() = new HelperPool; });
      current() = new HelperPool;
      return current();
    }();
    (void)pool;
    return *current();
  }

  // Hands task to a pool thread: a spinning one takes it, else a sleeping one is woken, else one
  // more is started. False (task dropped) when no thread is free and none can be started (the
  // system's limit); the caller then runs its chunks itself. Throws only std::bad_alloc, with the
  // task not queued.
  bool run(std::function<void()> task) {
    std::lock_guard lock(mu_);
    tasks_.push_back(std::move(task));
    queued_.store(tasks_.size(), std::memory_order_release);
    if (spinning_ >= tasks_.size()) return true;  // a spinning thread takes it: no wake-up
    if (idle_ >= tasks_.size()) {
      cv_.notify_one();
      return true;
    }
    try {
      std::thread([this] { serve(); }).detach();
      return true;
    } catch (...) {
      tasks_.pop_back();
      queued_.store(tasks_.size(), std::memory_order_release);
      return false;
    }
  }

 private:
  static HelperPool*& current() {
    static HelperPool* p = nullptr;
    return p;
  }

  void serve() {
    std::unique_lock lock(mu_);
    for (;;) {
      if (tasks_.empty()) {
        ++idle_;
        ++spinning_;
        lock.unlock();
        spinFor(kSpinMicros, [&] { return queued_.load(std::memory_order_acquire) > 0; });
        lock.lock();
        --spinning_;
        while (tasks_.empty()) cv_.wait(lock);
        --idle_;
      }
      std::function<void()> task = std::move(tasks_.front());
      tasks_.pop_front();
      queued_.store(tasks_.size(), std::memory_order_release);
      lock.unlock();
      task();
      task = nullptr;  // its captures go before the thread waits again
      lock.lock();
    }
  }

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;  // guarded by mu_
  size_t idle_ = 0;                           // threads waiting in serve(), guarded by mu_
  size_t spinning_ = 0;                       // of which in their spin (the rest sleep), guarded by mu_
  std::atomic<size_t> queued_{0};             // tasks_.size(), for the spin
};

}  // namespace

int availableThreads(int threads) {
  int const t = resolveThreads(threads);
  return t_thread_budget > 0 ? std::min(t, t_thread_budget) : t;
}

bool parallelFor(int64_t num_chunks, int threads, std::function<void(int64_t)> const& work,
                 std::function<bool(double)> const& progress) {
  if (num_chunks <= 0) return true;
  std::atomic<int64_t> next{0};
  std::atomic<int64_t> done{0};
  std::atomic<bool> stop{false};
  int const given = availableThreads(threads);
  int const n = static_cast<int>(std::min<int64_t>(given, num_chunks));
  int const inner = n >= 2 ? std::max(1, given / n) : t_thread_budget;  // for loops inside a chunk
  ThreadBudget const mark(inner);  // the calling thread's chunks, and (below) the helpers'
  std::mutex mu;
  std::condition_variable cv;
  std::atomic<int> running{n - 1};  // helpers still working, decremented under mu
  auto take = [&]() -> int64_t {
    if (stop.load(std::memory_order_relaxed)) return -1;
    int64_t const c = next.fetch_add(1);
    return c < num_chunks ? c : -1;
  };
  // The gate holds back one helper of this loop (with two threads or more; else of the loops
  // inside its chunks, which get its budget): the loops inside the chunks of a gated loop run on
  // the threads it gives them.
  BesideGate* const gate = n >= 2 ? t_gate : nullptr;
  BesideGate* const outer_gate = t_gate;
  if (gate) t_gate = nullptr;
  // The first exception of a chunk (or of progress), rethrown on the calling thread once every
  // helper is done; it stops the loop as a stop request does. Guarded by mu.
  std::exception_ptr failure;
  auto fail = [&](std::exception_ptr e) {
    {
      std::lock_guard lock(mu);
      if (!failure) failure = std::move(e);
    }
    stop.store(true);
  };
  auto helper = [&](bool gated) {
    ThreadBudget const in_chunk(inner);
    try {
      if (gated) {
        std::unique_lock lock(gate->mu);
        gate->cv.wait(lock, [&] {
          return gate->open || stop.load() || next.load() >= num_chunks;
        });
      }
      for (int64_t c; (c = take()) >= 0;) {
        work(c);
        done.fetch_add(1);
        if (progress) cv.notify_one();
      }
    } catch (...) {
      fail(std::current_exception());
    }
    std::lock_guard lock(mu);
    running.fetch_sub(1, std::memory_order_release);
    cv.notify_one();
  };
  for (int t = 1; t < n; ++t) {
    bool const gated = gate != nullptr && t == n - 1;
    bool started = false;
    try {
      started = HelperPool::get().run([&helper, gated] { helper(gated); });
    } catch (...) {
      fail(std::current_exception());
    }
    if (!started) running.fetch_sub(1);  // never will: the others (and the caller) take its chunks
  }
  bool ok = true;
  auto tell = [&] {
    try {
      if (ok && progress && !progress(double(done.load()) / double(num_chunks))) {
        ok = false;
        stop.store(true);
      }
    } catch (...) {
      fail(std::current_exception());
    }
  };
  try {
    for (int64_t c; (c = take()) >= 0;) {
      work(c);
      done.fetch_add(1);
      tell();
    }
  } catch (...) {
    fail(std::current_exception());
  }
  if (gate) gate->poke();
  // No chunk left to take: the calling thread keeps reporting (and so keeps a stop request
  // effective) while the helpers finish theirs.
  // A short spin first (helpers usually end within microseconds of the caller); the lock taken
  // after it is the helpers' last use of mu and cv, which end with this call.
  spinFor(kSpinMicros, [&] { return running.load(std::memory_order_acquire) == 0; });
  {
    std::unique_lock lock(mu);
    while (running.load() > 0) {
      cv.wait_for(lock, std::chrono::milliseconds(100));
      if (progress && running.load() > 0) {  // also when nothing finished: a heartbeat that can cancel
        lock.unlock();
        tell();
        lock.lock();
      }
    }
  }
  t_gate = outer_gate;
  if (failure) std::rethrow_exception(failure);
  if (ok && done.load() == num_chunks) tell();  // the final 1.0 when the caller ran no last chunk
  if (failure) std::rethrow_exception(failure);
  return ok;
}

bool parallelForTicked(int64_t num_chunks, int threads, std::vector<double> const& weights,
                       std::function<void(int64_t, std::function<bool(double)> const&)> const& work,
                       std::function<bool(double)> const& progress) {
  if (num_chunks <= 0) return true;
  size_t const n = static_cast<size_t>(num_chunks);
  std::vector<double> w(n, 1.0);
  if (weights.size() == n) {
    for (size_t c = 0; c < n; ++c) w[c] = weights[c] > 0 ? weights[c] : 0.0;
  }
  double total = 0;
  for (double x : w) total += x;
  if (!(total > 0)) {
    std::fill(w.begin(), w.end(), 1.0);
    total = static_cast<double>(n);
  }
  std::vector<std::atomic<double>> part(n);
  for (auto& a : part) a.store(0.0, std::memory_order_relaxed);
  std::atomic<bool> cancelled{false};
  std::thread::id const caller = std::this_thread::get_id();
  double last = 0;  // the overall fraction reported last (never decreases)
  auto overall = [&] {
    double sum = 0;
    for (size_t c = 0; c < n; ++c) sum += w[c] * part[c].load(std::memory_order_relaxed);
    last = std::max(last, std::min(1.0, sum / total));
    return last;
  };
  auto tell = [&]() -> bool {
    if (cancelled.load()) return false;
    if (progress && !progress(overall())) cancelled.store(true);
    return !cancelled.load();
  };
  auto chunk = [&](int64_t c) {
    auto tick = [&, c](double f) -> bool {
      double const clamped = std::clamp(f, 0.0, 1.0);
      double prev = part[static_cast<size_t>(c)].load(std::memory_order_relaxed);
      if (clamped > prev) part[static_cast<size_t>(c)].store(clamped, std::memory_order_relaxed);
      if (std::this_thread::get_id() == caller) return tell();
      return !cancelled.load();
    };
    if (cancelled.load()) return;
    work(c, tick);
    part[static_cast<size_t>(c)].store(1.0, std::memory_order_relaxed);
  };
  // parallelFor's own progress: after the caller's chunks and every 100 ms while it waits.
  bool const ok = parallelFor(num_chunks, threads, chunk, [&](double) { return tell(); });
  return ok && !cancelled.load();
}

void runBeside(std::function<void()> const& side, std::function<void()> const& main) {
  int const budget = t_thread_budget;  // the side thread shares the caller's
  BesideGate gate;
  std::thread t([&side, &gate, budget] {
    ThreadBudget const b(budget);
    side();
    gate.release();
  });
  {
    BesideGate* const saved = t_gate;
    t_gate = &gate;
    main();
    t_gate = saved;
  }
  t.join();
}

}  // namespace sigparam
