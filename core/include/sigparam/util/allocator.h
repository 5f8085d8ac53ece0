// The process's memory settings for a bake: called first thing by the server and by the `sigparam`
// CLI for the subcommands that bake or measure (bake, eval, analyze)
// (the library itself never changes them; a program embedding it may call this too).
//
// On this project's 2-core VM a page fault costs microseconds, and the stages fill tens of MB of
// fresh arrays each (a BVH's items and nodes, sorted edge sides, blocks of sample points), so that
// faulting pages in was a large share of the work: building fandisk-high's BVH took 179 ms at two
// threads with 4 KiB pages and 45 ms with transparent huge pages (docs/BENCHMARKS.md "Pages").
// Two settings:
//
// - Transparent huge pages for the heap (glibc's tunable glibc.malloc.hugetlb=1: malloc asks the
//   kernel for 2 MiB pages with madvise where the kernel allows it). A tunable is read when the
//   process starts only, so configureProcessMemory adds it to GLIBC_TUNABLES and executes the
//   program again (/proc/self/exe, the same arguments and process id) — unless GLIBC_TUNABLES
//   already names glibc.malloc.hugetlb (set it to 0 to opt out), the kernel's
//   /sys/kernel/mm/transparent_hugepage/enabled says "never" or is absent, or the exec fails (then
//   the process goes on with 4 KiB pages).
// - glibc's mmap threshold fixed at kMmapThreshold (its own upper bound for the adaptive one; larger
//   blocks are still mapped and returned on free) and its trim threshold at kTrimThreshold, so that
//   short-lived arrays are reused from the heap instead of being mapped, returned and faulted in
//   again; at most kTrimThreshold of free memory at the top of each arena stays mapped.
#pragma once

#include <cstddef>

namespace sigparam {

inline constexpr size_t kMmapThreshold = size_t{32} << 20;
inline constexpr size_t kTrimThreshold = size_t{16} << 20;

// argv: main's, null-terminated (argv[argc] == nullptr). Returns (when it does not execute the
// program again) true when the mmap and trim thresholds took effect; false where the C library is
// not glibc.
bool configureProcessMemory(char** argv);

// Whether this process's heap is on transparent huge pages: GLIBC_TUNABLES names
// glibc.malloc.hugetlb with a value other than 0 and the kernel allows them.
bool heapOnHugePages();

}  // namespace sigparam
