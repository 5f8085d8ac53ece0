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

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <thread>

namespace sigparam {

inline constexpr size_t kMmapThreshold = size_t{32} << 20;
inline constexpr int kDefaultTopPad = 128 << 10;  // glibc's M_TOP_PAD default (DEFAULT_TOP_PAD)
inline constexpr size_t kTrimThreshold = size_t{16} << 20;

// argv: main's, null-terminated (argv[argc] == nullptr). Returns (when it does not execute the
// program again) true when the mmap and trim thresholds took effect; false where the C library is
// not glibc.
bool configureProcessMemory(char** argv);

// Whether this process's heap is on transparent huge pages: GLIBC_TUNABLES names
// glibc.malloc.hugetlb with a value other than 0 and the kernel allows them.
bool heapOnHugePages();

// Faults in fresh heap on a thread of its own while the caller goes on: for a process that is
// about to run a bake, whose load stage (reading and parsing the inputs) runs on one core and fills
// fresh memory. On this project's VM the first touch of memory that the host has taken back costs
// about 2.7 ms per 2 MiB page instead of 0.2 ms: fandisk-low at 1024 took 1.42–1.48 s a few idle
// seconds after another run and 1.33–1.38 s right after one, the difference in load, signal and
// bake (docs/BENCHMARKS.md "Warm pages"), so the idle core takes those faults.
//
// It sets glibc's top pad (M_TOP_PAD) to `bytes`, so that the main arena (the heap of the thread
// that constructs it: the program's main thread) grows by about that much at once (less the free
// space already at its top); it grows it, and populates that range (madvise MADV_POPULATE_WRITE:
// pages made resident and writable, their contents untouched, so the range may be in use
// meanwhile) 2 MiB at a time until it is done or stop() is called. stop() sets the pad back to
// glibc's default (kDefaultTopPad), so that the arenas trim as before: what is still free at the
// top may be given back. Only with glibc 2.33 or later on Linux 5.14 or later, and where the heap
// can grow in place (the mmap threshold above the probe's size: configureProcessMemory); elsewhere
// it does nothing (rangeBytes() is 0). It starts its thread whatever the bake's thread count. The
// process's resident memory grows by up to `bytes` at once, as the bake would have made it grow.
class HeapPrefault {
 public:
  explicit HeapPrefault(size_t bytes);
  ~HeapPrefault();  // stop(), then waits for the thread
  HeapPrefault(HeapPrefault const&) = delete;
  HeapPrefault& operator=(HeapPrefault const&) = delete;

  // Asks the thread to stop after the 2 MiB it is on, and sets the pad back (returns at once; call
  // it where the bake has no other thread allocating, as the CLI does between stages).
  void stop();
  // Waits until the thread has populated the range or stopped.
  void wait();
  uintptr_t rangeBegin() const { return begin_; }  // where the heap grew (page-aligned)
  size_t rangeBytes() const { return range_; }     // by how much (0: nothing to do)
  size_t populated() const { return populated_.load(std::memory_order_relaxed); }

 private:
  uintptr_t begin_ = 0;
  size_t range_ = 0;
  std::atomic<bool> stop_{false}, pad_restored_{false};
  std::atomic<size_t> populated_{0};
  std::thread thread_;
};

// How much a local bake of inputs of input_bytes (the files' sizes) populates with HeapPrefault:
// 24 bytes per input byte (fandisk-low with fandisk-high, 5.3 MB of GLB: 121 MiB, about what their
// load and the signal mesh's hierarchy fill), at most kMaxPrefaultBytes; 0 below
// kMinPrefaultBytes, not worth a thread.
inline constexpr size_t kMaxPrefaultBytes = size_t{128} << 20;
inline constexpr size_t kMinPrefaultBytes = size_t{8} << 20;
size_t prefaultBytesFor(uint64_t input_bytes);

}  // namespace sigparam
