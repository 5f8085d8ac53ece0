// The one parallel loop of sigparam. Every stage that uses more than one thread goes through
// parallelFor (or runBeside below); nothing else in core starts a thread.
//
// Guarantees, stated once for every caller:
// - Determinism. work(c) runs exactly once for every chunk c in [0, num_chunks) (unless the loop is
//   stopped); which thread runs which chunk is unspecified. A caller whose work(c) writes only the
//   outputs of chunk c (disjoint slots, or a per-chunk partial result combined afterwards in chunk
//   order, never accumulated in completion order) gets the same result for every thread count.
//   Chunk boundaries must therefore not depend on the thread count.
// - Progress and cancellation. progress(fraction of chunks done) is called on the calling thread
//   only (callbacks need not be thread-safe): after each chunk the calling thread finishes, and,
//   once no chunk is left to take, whenever another thread finishes one and at least every 100 ms
//   while it waits (a heartbeat that can cancel), with a last call at 1.0. The fraction never
//   decreases. When it returns false no further chunk starts on any thread, the chunks already
//   running finish, and parallelFor returns false. A caller keeps chunks small enough that one chunk
//   ends well within a second (or uses parallelForTicked below).
// - Threads. `threads` = 0 means every hardware thread; n > 0 at most n threads, the calling thread
//   being one of them. No more threads than chunks are started. A parallelFor inside a chunk of
//   another one that runs n ≥ 2 threads out of the t it was given uses at most t / n (at least 1):
//   nested loops share the threads out instead of multiplying them (on two threads, a loop inside
//   a chunk runs on its calling thread alone, and starts no thread per chunk). The helper threads
//   are kept in a process-wide pool between loops (a thread is started only when none is free, so
//   a loop never waits for another one's helpers); they spin for about 50 us after a loop, then
//   sleep. Where no thread can be started (the system's limit), a loop runs on fewer threads.
// - Exceptions. An exception thrown by work (on any thread) or by progress stops the loop as a stop
//   request does (no further chunk starts); once the chunks in flight have ended, the first such
//   exception is rethrown on the calling thread.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

namespace sigparam {

// The number of threads parallelFor uses for `threads`: the hardware concurrency for 0 (at least
// 1), else threads itself.
int resolveThreads(int threads);

// The threads a parallelFor called here with `threads` may use: resolveThreads(threads), or fewer
// inside a chunk of another parallel loop (the nested rule above).
int availableThreads(int threads);

// Runs work(c) for every chunk c in [0, num_chunks) on up to availableThreads(threads) threads (see
// the guarantees above). Returns false when progress asked to stop, true otherwise.
bool parallelFor(int64_t num_chunks, int threads, std::function<void(int64_t)> const& work,
                 std::function<bool(double)> const& progress = {});

// For chunks that take long (a chart's optimization): work(c, tick) may call tick(f), f in [0, 1]
// the part of chunk c done, from any thread, as often as it likes. The overall fraction is
// Σ_c weight_c·f_c / Σ_c weight_c (a finished chunk counts 1; weights empty = all 1), and
// progress(overall) is called on the calling thread only: from ticks of the chunks it runs itself,
// after each of its chunks, and every 100 ms while it waits for the other threads. Once progress has
// returned false every tick returns false (on every thread), so the chunks in flight can stop
// early; no further chunk starts and parallelForTicked returns false. Chunks are started in index
// order: give the longest ones the smallest indices.
bool parallelForTicked(int64_t num_chunks, int threads, std::vector<double> const& weights,
                       std::function<void(int64_t, std::function<bool(double)> const&)> const& work,
                       std::function<bool(double)> const& progress);

// Runs side() on a thread of its own while main() runs on the calling thread; returns when both
// have. For two independent stages one of which is serial. The loops inside side() may use their
// own threads (side shares the caller's budget, as a chunk would); a loop that main() starts on its
// thread runs one helper fewer until side() is done, when that helper joins it (the side thread
// stands for it meanwhile: the threads running stay the ones given). Neither may throw: an
// exception escaping either ends the process.
void runBeside(std::function<void()> const& side, std::function<void()> const& main);

}  // namespace sigparam
