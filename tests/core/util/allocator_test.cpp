#include "sigparam/util/allocator.h"

#include <gtest/gtest.h>
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

namespace sigparam {
namespace {

// Sets GLIBC_TUNABLES (unset for nullptr) for the test's scope; restores it after.
class Tunables {
 public:
  explicit Tunables(char const* value) {
    char const* old = std::getenv("GLIBC_TUNABLES");
    had_ = old != nullptr;
    if (had_) old_ = old;
    if (value) setenv("GLIBC_TUNABLES", value, 1); else unsetenv("GLIBC_TUNABLES");
  }
  ~Tunables() {
    if (had_) setenv("GLIBC_TUNABLES", old_.c_str(), 1); else unsetenv("GLIBC_TUNABLES");
  }

 private:
  bool had_ = false;
  std::string old_;
};

// The tunable's value as GLIBC_TUNABLES gives it, and the kernel's setting read here on its own.
TEST(Allocator, TheHeapIsOnHugePagesWhenTheTunableIsNamedNotZeroAndTheKernelAllowsThem) {
  std::string thp;
  std::getline(std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled"), thp);
  bool const allowed = !thp.empty() && thp.find("[never]") == std::string::npos;
  { Tunables t(nullptr); EXPECT_FALSE(heapOnHugePages()); }
  { Tunables t("glibc.malloc.hugetlb=1"); EXPECT_EQ(heapOnHugePages(), allowed); }
  { Tunables t("glibc.malloc.trim_threshold=1024:glibc.malloc.hugetlb=2"); EXPECT_EQ(heapOnHugePages(), allowed); }
  { Tunables t("glibc.malloc.hugetlb=0"); EXPECT_FALSE(heapOnHugePages()); }
  { Tunables t("glibc.malloc.hugetlbx=1:glibc.malloc.arena_max=2"); EXPECT_FALSE(heapOnHugePages()); }
  { Tunables t("xglibc.malloc.hugetlb=1"); EXPECT_FALSE(heapOnHugePages()); }
}

// Without argv nothing is executed again: the thresholds are set and the call returns.
TEST(Allocator, WithoutArgvTheThresholdsAreSetInPlace) {
  Tunables t(nullptr);
#if defined(__GLIBC__)
  EXPECT_TRUE(configureProcessMemory(nullptr));
#else
  EXPECT_FALSE(configureProcessMemory(nullptr));
#endif
  EXPECT_EQ(std::getenv("GLIBC_TUNABLES"), nullptr);
}

TEST(Allocator, PrefaultBytesAre24PerInputByteBetweenTheBounds) {
  EXPECT_EQ(prefaultBytesFor(0), 0u);
  EXPECT_EQ(prefaultBytesFor(kMinPrefaultBytes / 24 - 1), 0u);  // a small bake: nothing
  EXPECT_EQ(prefaultBytesFor(1'000'000), 24'000'000u);
  EXPECT_EQ(prefaultBytesFor(5'283'716), 24u * 5'283'716u);  // fandisk-low + fandisk-high
  EXPECT_LE(prefaultBytesFor(uint64_t{1} << 40), kMaxPrefaultBytes);
  EXPECT_GT(prefaultBytesFor(uint64_t{1} << 40), kMaxPrefaultBytes - 24);
}

#if defined(__GLIBC__) && defined(__linux__) && defined(MADV_POPULATE_WRITE) && \
    (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
// The pages of [begin, begin + bytes) that are resident (mincore).
size_t residentBytes(uintptr_t begin, size_t bytes) {
  size_t const page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  std::vector<unsigned char> in((bytes + page - 1) / page);
  if (mincore(reinterpret_cast<void*>(begin), bytes, in.data()) != 0) return 0;
  size_t n = 0;
  for (unsigned char c : in) n += (c & 1) ? page : 0;
  return n;
}

// The heap grows by about the bytes asked for, and the thread makes all of it resident; a
// prefault stopped at once does not go on. (glibc on Linux 5.14+: the tests' machine.)
TEST(Allocator, HeapPrefaultMakesTheGrownHeapResidentAndStopsWhenAsked) {
  ASSERT_TRUE(configureProcessMemory(nullptr));  // the mmap threshold the probe needs
  malloc_trim(0);  // a top left free by other tests (or a repetition of this one) is given back
  size_t const want = size_t{16} << 20;
  {
    HeapPrefault p(want);
    ASSERT_GE(p.rangeBytes(), want - (size_t{1} << 20));  // about the pad (less the top's old free space)
    p.wait();
    EXPECT_EQ(p.populated(), p.rangeBytes());
    // Resident now, though nothing but the thread's madvise asked for it (malloc writes only the
    // top chunk's header at its start).
    EXPECT_EQ(residentBytes(p.rangeBegin(), p.rangeBytes()), p.rangeBytes());
  }
  malloc_trim(0);
  // 1 GiB takes far longer than a stop issued at once (tens of ms even where a 2 MiB page is
  // faulted in 0.1 ms; about 0.7 s here).
  HeapPrefault big(size_t{1} << 30);
  if (big.rangeBytes() == 0) GTEST_SKIP() << "the heap cannot grow by 1 GiB here (ulimit -v?)";
  big.stop();
  big.wait();
  EXPECT_LT(big.populated(), big.rangeBytes() / 2);
}
#endif

}  // namespace
}  // namespace sigparam
