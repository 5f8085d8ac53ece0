// A small deterministic parallel loop over numbered chunks, used by bake and eval. Results must be
// written per chunk (never accumulated across chunks in completion order) so they do not depend on
// the thread count.
#pragma once

#include <cstdint>
#include <functional>

namespace sigparam {

// Runs work(c) for every chunk c in [0, num_chunks) on `threads` threads (the calling thread is one
// of them). After each chunk finished by the calling thread, progress(fraction done) is called (on
// the calling thread only); if it returns false the loop stops early and parallelChunks returns
// false. work must be thread-safe for distinct chunks.
bool parallelChunks(int64_t num_chunks, int threads, std::function<void(int64_t)> const& work,
                    std::function<bool(double)> const& progress = {});

}  // namespace sigparam
