// The process's heap settings for a bake: called first thing by the `sigparam` CLI and the server
// (the library itself never changes them; a program embedding it may call this too).
//
// glibc serves a request from 128 KiB up with a fresh mmap until its threshold has adapted, and gives
// the top of the heap back once 128 KiB of it are free; every such block is faulted in again page by
// page when it is next used, and the bake's stages allocate and drop arrays of that size all the time
// (a sorted array of edge sides, a block of sample points, a chart's system). On this project's
// 2-core VM a page fault costs microseconds: fandisk-low at 1024 spent about 7 % of its wall time
// faulting pages it had just returned (docs/BENCHMARKS.md "The heap kept").
//
// configureAllocator() sets the mmap threshold to kMmapThreshold (glibc's own upper bound for its
// adaptive threshold; larger blocks are still mapped and returned on free) and the trim threshold to
// kTrimThreshold, so that at most that much free memory at the top of each arena stays mapped. The
// peak RSS grows by at most about that much per arena. No effect but returning false where the C
// library is not glibc.
#pragma once

#include <cstddef>

namespace sigparam {

inline constexpr size_t kMmapThreshold = size_t{32} << 20;
inline constexpr size_t kTrimThreshold = size_t{16} << 20;

// true when both settings took effect.
bool configureAllocator();

}  // namespace sigparam
