#include "sigparam/util/allocator.h"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <string>
#include <system_error>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace sigparam {
namespace {

constexpr char kHugeTunable[] = "glibc.malloc.hugetlb";

// The value GLIBC_TUNABLES gives glibc.malloc.hugetlb, "" when it names none.
std::string hugeTunableValue() {
  char const* env = std::getenv("GLIBC_TUNABLES");
  if (env == nullptr) return "";
  std::string const t(env);
  std::string const key = std::string(kHugeTunable) + "=";
  size_t at = 0;
  while (at < t.size()) {
    size_t const end = std::min(t.find(':', at), t.size());
    if (t.compare(at, key.size(), key) == 0) return t.substr(at + key.size(), end - at - key.size());
    at = end + 1;
  }
  return "";
}

bool kernelAllowsHugePages() {
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  if (!in || !std::getline(in, line)) return false;
  return line.find("[never]") == std::string::npos;
}

}  // namespace

bool heapOnHugePages() {
  std::string const v = hugeTunableValue();
  return !v.empty() && v != "0" && kernelAllowsHugePages();
}

bool configureProcessMemory(char** argv) {
#if defined(__GLIBC__)
  if (argv != nullptr && argv[0] != nullptr && hugeTunableValue().empty() && kernelAllowsHugePages()) {
    char const* env = std::getenv("GLIBC_TUNABLES");
    bool const had = env != nullptr;
    std::string const before = had ? env : "";
    std::string const value = (before.empty() ? "" : before + ":") + kHugeTunable + "=1";
    // The tunable now set is also what keeps the program executed again from doing it once more.
    if (setenv("GLIBC_TUNABLES", value.c_str(), 1) == 0) execv("/proc/self/exe", argv);
    // Here only when the exec failed: go on as we are, with the environment as it was.
    if (had) setenv("GLIBC_TUNABLES", before.c_str(), 1); else unsetenv("GLIBC_TUNABLES");
  }
  // mallopt returns 1 on success. Setting either also stops glibc adapting them on its own.
  bool const mmap_ok = mallopt(M_MMAP_THRESHOLD, static_cast<int>(kMmapThreshold)) == 1;
  bool const trim_ok = mallopt(M_TRIM_THRESHOLD, static_cast<int>(kTrimThreshold)) == 1;
  return mmap_ok && trim_ok;
#else
  (void)argv;
  return false;
#endif
}

size_t prefaultBytesFor(uint64_t input_bytes) {
  uint64_t const want = std::min<uint64_t>(input_bytes, kMaxPrefaultBytes / 24) * 24;
  return want < kMinPrefaultBytes ? 0 : static_cast<size_t>(want);
}

HeapPrefault::HeapPrefault(size_t bytes) {
#if defined(__GLIBC__) && defined(__linux__) && defined(MADV_POPULATE_WRITE) && \
    (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))  // mallinfo2
  if (bytes == 0 || bytes > static_cast<size_t>(std::numeric_limits<int>::max())) return;
  // A block larger than the top's free space (keepcost: the main arena's top chunk) makes the heap
  // grow by it plus the pad; below the mmap threshold, or it would be mapped instead.
  size_t const top = mallinfo2().keepcost;
  if (top + (size_t{1} << 20) >= kMmapThreshold) return;
  if (mallopt(M_TOP_PAD, static_cast<int>(bytes)) != 1) return;
  uintptr_t const before = reinterpret_cast<uintptr_t>(sbrk(0));
  void* volatile probe = malloc(top + (size_t{1} << 20));  // volatile: or the pair is dropped
  free(probe);
  uintptr_t const after = reinterpret_cast<uintptr_t>(sbrk(0));
  uintptr_t const page = static_cast<uintptr_t>(sysconf(_SC_PAGESIZE));
  uintptr_t const begin = (before + page - 1) / page * page, end = after / page * page;
  // Populating one page here tells whether the kernel can (5.14+; not under a seccomp filter
  // that refuses it); the pad goes back to glibc's default when there is nothing to do.
  if (before == static_cast<uintptr_t>(-1) || end <= begin ||
      madvise(reinterpret_cast<void*>(begin), page, MADV_POPULATE_WRITE) != 0) {
    mallopt(M_TOP_PAD, kDefaultTopPad);
    return;
  }
  begin_ = begin;
  range_ = end - begin;
  try {
    thread_ = std::thread([this] {
      constexpr size_t kStep = size_t{2} << 20;  // short steps: others' mmap calls wait at most one
      for (size_t at = 0; at < range_ && !stop_.load(std::memory_order_relaxed); at += kStep) {
        size_t const n = std::min(kStep, range_ - at);
        if (madvise(reinterpret_cast<void*>(begin_ + at), n, MADV_POPULATE_WRITE) != 0) break;
        populated_.fetch_add(n, std::memory_order_relaxed);
      }
    });
  } catch (std::system_error const&) {  // no thread to be had: the bake faults its pages itself
    range_ = 0;
    mallopt(M_TOP_PAD, kDefaultTopPad);
  }
#else
  (void)bytes;
#endif
}

void HeapPrefault::stop() {
  stop_.store(true, std::memory_order_relaxed);
#if defined(__GLIBC__)
  // From here on the arenas trim as before: a pad this large would keep up to `bytes` free in each
  // of them (the pool threads' too) for the rest of the process.
  if (range_ > 0 && !pad_restored_.exchange(true)) mallopt(M_TOP_PAD, kDefaultTopPad);
#endif
}

void HeapPrefault::wait() {
  if (thread_.joinable()) thread_.join();
}

HeapPrefault::~HeapPrefault() {
  stop();
  wait();
}

}  // namespace sigparam
