// parallelFor (util/parallel.h): every chunk once, per-chunk results independent of the thread
// count, progress on the calling thread only, and a stop that starts no further chunk.
#include "sigparam/util/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <algorithm>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <csignal>
#include <sys/wait.h>
#include <unistd.h>

namespace sigparam {
namespace {

TEST(ParallelFor, RunsEveryChunkExactlyOnceForAnyThreadCount) {
  for (int threads : {0, 1, 2, 3, 8, 64}) {
    int64_t const n = 1000;
    std::vector<std::atomic<int>> runs(n);
    EXPECT_TRUE(parallelFor(n, threads, [&](int64_t c) { runs[c].fetch_add(1); }));
    for (int64_t c = 0; c < n; ++c) ASSERT_EQ(runs[c].load(), 1) << "chunk " << c << " threads " << threads;
  }
  EXPECT_TRUE(parallelFor(0, 4, [](int64_t) { FAIL() << "no chunk to run"; }));
}

TEST(ParallelFor, PerChunkResultsCombinedInChunkOrderDoNotDependOnThreads) {
  // A sum that is sensitive to the order of additions: combined per chunk in chunk order, it is
  // bit-identical for every thread count.
  auto sumWith = [](int threads) {
    int64_t const chunks = 97;
    std::vector<double> part(chunks, 0.0);
    (void)parallelFor(chunks, threads, [&](int64_t c) {
      for (int i = 0; i < 1000; ++i) part[c] += 1.0 / (1.0 + double(c * 1000 + i));
    });
    double total = 0;
    for (double p : part) total += p;
    return total;
  };
  double const one = sumWith(1);
  for (int threads : {2, 3, 7, 0}) EXPECT_EQ(sumWith(threads), one) << threads;
}

TEST(ParallelFor, ProgressRunsOnTheCallingThreadAndIsMonotone) {
  std::thread::id const caller = std::this_thread::get_id();
  std::vector<double> seen;
  bool ok = parallelFor(200, 4, [](int64_t) {}, [&](double f) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    seen.push_back(f);
    return true;
  });
  EXPECT_TRUE(ok);
  ASSERT_FALSE(seen.empty());
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i], seen[i - 1]);
  for (double f : seen) EXPECT_TRUE(f > 0 && f <= 1);
}

TEST(ParallelFor, AStopStartsNoFurtherChunk) {
  std::atomic<int64_t> started{0};
  int64_t const n = 100000;
  bool const ok = parallelFor(n, 2, [&](int64_t) {
    started.fetch_add(1);
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }, [&](double) { return false; });
  EXPECT_FALSE(ok);
  // The caller stops after its first chunk; the other thread finishes at most the chunk it runs,
  // plus the few it may have started before it saw the stop.
  EXPECT_LT(started.load(), 100);
}

TEST(ParallelFor, WaitingCallerSendsHeartbeats) {
  // The helper runs a long chunk while the caller has nothing left: progress still comes, and a
  // false from it is seen by the loop.
  int calls = 0;
  auto const start = std::chrono::steady_clock::now();
  bool const ok = parallelFor(2, 2, [&](int64_t c) {
    if (c == 1) std::this_thread::sleep_for(std::chrono::milliseconds(450));
  }, [&](double) {
    ++calls;
    return true;
  });
  EXPECT_TRUE(ok);
  double const seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(calls, 3) << "heartbeats every 100 ms during " << seconds << " s";
}

TEST(ParallelForTicked, TicksFromAnyThreadReachTheCallerAsAWeightedFraction) {
  std::thread::id const caller = std::this_thread::get_id();
  std::vector<double> seen;
  std::vector<double> const weights = {3, 1, 1, 1};
  bool const ok = parallelForTicked(4, 2, weights, [&](int64_t, std::function<bool(double)> const& tick) {
    for (int i = 1; i <= 20; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      EXPECT_TRUE(tick(i / 20.0));
    }
  }, [&](double f) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    seen.push_back(f);
    return true;
  });
  EXPECT_TRUE(ok);
  ASSERT_GE(seen.size(), 10u);
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i], seen[i - 1]);
  EXPECT_DOUBLE_EQ(seen.back(), 1.0);
}

TEST(ParallelForTicked, ACancelStopsTheChunksInFlight) {
  // Two long chunks run at once; the caller's progress cancels after its first ticks: both chunks
  // see tick() return false and stop long before their 10 s, and no third chunk starts.
  std::atomic<int> started{0};
  auto const start = std::chrono::steady_clock::now();
  int calls = 0;
  bool const ok = parallelForTicked(8, 2, {}, [&](int64_t, std::function<bool(double)> const& tick) {
    started.fetch_add(1);
    for (int i = 1; i <= 1000; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      if (!tick(i / 1000.0)) return;
    }
  }, [&](double) { return ++calls < 3; });
  EXPECT_FALSE(ok);
  double const seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 1.0);
  EXPECT_LE(started.load(), 2);
}

// The threads availableThreads(inner) reports inside the chunks of an outer loop (the most any
// chunk saw), and whether an inner loop of 8 chunks ran them all on the outer chunk's own thread.
struct Nested {
  int available = 0;
  bool inner_on_caller = true;
};
Nested nested(int outer_chunks, int outer_threads, int inner_threads) {
  std::mutex mu;
  Nested r;
  parallelFor(outer_chunks, outer_threads, [&](int64_t) {
    int const available = availableThreads(inner_threads);
    std::thread::id const me = std::this_thread::get_id();
    std::atomic<bool> on_caller{true};
    parallelFor(8, inner_threads, [&](int64_t) {
      if (std::this_thread::get_id() != me) on_caller = false;
    });
    std::lock_guard lock(mu);
    r.available = std::max(r.available, available);
    r.inner_on_caller = r.inner_on_caller && on_caller;
  });
  return r;
}

// Nested loops share the threads out: a loop inside a chunk of one that runs n of its t threads
// gets t / n; a one-chunk (one-thread) outer loop leaves the inner its own.
TEST(ParallelFor, NestedLoopsShareTheThreadsOut) {
  Nested const two = nested(4, 2, 2);  // both threads taken: the inner loop runs on its caller
  EXPECT_EQ(two.available, 1);
  EXPECT_TRUE(two.inner_on_caller);
  EXPECT_EQ(nested(2, 4, 4).available, 2);  // 2 of 4 outer threads: 2 each
  EXPECT_EQ(nested(2, 4, 1).available, 1);  // never more than asked for
  EXPECT_EQ(nested(1, 4, 4).available, 4);  // one outer chunk, one thread: the inner takes all 4
  EXPECT_EQ(nested(2, 1, 3).available, 3);  // an outer loop on one thread: as if not nested
  EXPECT_EQ(nested(16, 8, 8).available, 1);  // every thread taken
  // Outside any loop (and after one) a loop has its threads again.
  EXPECT_EQ(availableThreads(3), 3);
  EXPECT_EQ(availableThreads(0), resolveThreads(0));
}

// runBeside: both run, at the same time (each waits for the other to start).
TEST(RunBeside, RunsBothAtOnceAndReturnsWhenBothHave) {
  std::atomic<bool> side_started{false}, main_started{false};
  std::thread::id side_id, main_id;
  runBeside(
      [&] {
        side_id = std::this_thread::get_id();
        side_started = true;
        while (!main_started) std::this_thread::yield();
      },
      [&] {
        main_id = std::this_thread::get_id();
        main_started = true;
        while (!side_started) std::this_thread::yield();
      });
  EXPECT_TRUE(side_started && main_started);
  EXPECT_EQ(main_id, std::this_thread::get_id());
  EXPECT_NE(side_id, main_id);
}

// While the side task runs it stands for one of the threads of main's loops: a loop of two threads
// runs its chunks on the calling thread alone, and its helper joins once the side task is done.
TEST(RunBeside, MainsLoopsRunOneThreadFewerUntilTheSideIsDone) {
  std::atomic<int> chunks_done{0};
  std::atomic<bool> side_done{false};
  std::thread::id const caller = std::this_thread::get_id();
  std::mutex mu;
  std::vector<std::pair<bool, std::thread::id>> ran;  // per chunk: side done when it started, its thread
  runBeside(
      [&] {
        while (chunks_done.load() < 20) std::this_thread::yield();
        side_done = true;
      },
      [&] {
        EXPECT_TRUE(parallelFor(200, 2, [&](int64_t) {
          bool const after = side_done.load();
          std::this_thread::sleep_for(std::chrono::microseconds(300));
          {
            std::lock_guard lock(mu);
            ran.emplace_back(after, std::this_thread::get_id());
          }
          ++chunks_done;
        }));
      });
  ASSERT_EQ(ran.size(), 200u);
  int before = 0, helper_after = 0;
  for (auto const& [after, id] : ran) {
    if (!after) {
      ++before;
      EXPECT_EQ(id, caller);  // the helper waited at the gate
    } else if (id != caller) {
      ++helper_after;
    }
  }
  EXPECT_GE(before, 20);
  EXPECT_GT(helper_after, 0);  // and joined
  // Outside runBeside the same loop uses both threads from the start.
  std::set<std::thread::id> ids;
  parallelFor(2, 2, [&](int64_t) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::lock_guard lock(mu);
    ids.insert(std::this_thread::get_id());
  });
  EXPECT_EQ(ids.size(), 2u);
}

// The helpers are kept between loops: a helper thread's thread_local state lives on from one loop
// to the next (a thread started per loop would begin each loop afresh, whatever its id).
thread_local int t_loops_seen = 0;
thread_local int t_last_loop = -1;
TEST(ParallelFor, HelperThreadsAreKeptBetweenLoops) {
  std::thread::id const caller = std::this_thread::get_id();
  std::atomic<int> most_loops_on_a_helper{0};
  for (int loop = 0; loop < 100; ++loop)
    ASSERT_TRUE(parallelFor(4, 4, [&](int64_t) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      if (std::this_thread::get_id() == caller) return;
      if (t_last_loop != loop) t_last_loop = loop, ++t_loops_seen;
      int seen = most_loops_on_a_helper.load();
      while (t_loops_seen > seen && !most_loops_on_a_helper.compare_exchange_weak(seen, t_loops_seen)) {
      }
    }));
  // Three helpers per loop: if they were the same threads every time, each saw all 100 loops; a
  // few more threads started while one was still finishing leave the most-used well above half.
  EXPECT_GE(most_loops_on_a_helper.load(), 50);
}

// Loops started at once from many threads, each with helpers of its own, and loops inside their
// chunks: every chunk runs once and every loop returns (a task never waits for a busy thread).
TEST(ParallelFor, ConcurrentAndNestedLoopsAllFinish) {
  constexpr int kCallers = 8;
  std::vector<std::atomic<int>> inner_runs(kCallers * 16 * 8);
  std::vector<std::thread> callers;
  std::atomic<int> ok{0};
  for (int t = 0; t < kCallers; ++t)
    callers.emplace_back([&, t] {
      bool const done = parallelFor(16, 4, [&](int64_t c) {
        parallelFor(8, 4, [&](int64_t d) { inner_runs[(t * 16 + c) * 8 + d].fetch_add(1); });
      });
      if (done) ok.fetch_add(1);
    });
  for (auto& c : callers) c.join();
  EXPECT_EQ(ok.load(), kCallers);
  for (size_t i = 0; i < inner_runs.size(); ++i) ASSERT_EQ(inner_runs[i].load(), 1) << i;
}

// An exception thrown in a chunk (here on whichever thread runs chunk 5, 6 or 7) leaves parallelFor
// on the calling thread, and only once every chunk in flight has ended (the helpers still use the
// caller's state until then); the loops after it run as usual.
TEST(ParallelFor, AnExceptionInAChunkIsRethrownOnceTheChunksInFlightHaveEnded) {
  for (int round = 0; round < 20; ++round) {
    std::atomic<int> in_flight{0}, ran{0};
    bool caught = false;
    try {
      parallelFor(64, 4, [&](int64_t c) {
        ++in_flight;
        std::this_thread::sleep_for(std::chrono::microseconds(300));
        ++ran;
        --in_flight;
        if (c == 5 + round % 3) throw std::runtime_error("chunk " + std::to_string(c));
      });
    } catch (std::runtime_error const& e) {
      caught = true;
      EXPECT_EQ(std::string(e.what()), "chunk " + std::to_string(5 + round % 3));
      EXPECT_EQ(in_flight.load(), 0) << "a chunk was still running when the exception left";
    }
    EXPECT_TRUE(caught);
    EXPECT_LT(ran.load(), 64) << "the exception stops the loop";
  }
  std::atomic<int> after{0};
  EXPECT_TRUE(parallelFor(100, 4, [&](int64_t) { ++after; }));
  EXPECT_EQ(after.load(), 100);
  // From progress too (on the calling thread).
  EXPECT_THROW(parallelFor(100, 2, [](int64_t) {}, [](double f) -> bool {
                 if (f > 0.1) throw std::logic_error("progress");
                 return true;
               }),
               std::logic_error);
}

// A child of fork() has none of its parent's threads: its loops start helpers of their own.
TEST(ParallelFor, RunsInAForkedChild) {
  ASSERT_TRUE(parallelFor(4, 4, [](int64_t) { std::this_thread::sleep_for(std::chrono::milliseconds(1)); }));
  pid_t const pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::atomic<int> runs{0};
    std::set<std::thread::id> ids;
    std::mutex mu;
    bool const done = parallelFor(4, 4, [&](int64_t) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::lock_guard lock(mu);
      ids.insert(std::this_thread::get_id());
      ++runs;
    });
    ::_exit(done && runs.load() == 4 && ids.size() >= 2 ? 0 : 1);
  }
  int status = 0;
  auto const deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  pid_t got = 0;
  while ((got = ::waitpid(pid, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (got == 0) ::kill(pid, SIGKILL), ::waitpid(pid, &status, 0);
  ASSERT_EQ(got, pid) << "the child's loop did not end";
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(ParallelFor, ZeroThreadsMeansTheHardware) {
  EXPECT_GE(resolveThreads(0), 1);
  EXPECT_EQ(resolveThreads(0), std::max(1, int(std::thread::hardware_concurrency())));
  EXPECT_EQ(resolveThreads(3), 3);
}

}  // namespace
}  // namespace sigparam
