#include "sigparam/util/allocator.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>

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

}  // namespace
}  // namespace sigparam
