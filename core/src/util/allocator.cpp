#include "sigparam/util/allocator.h"

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <string>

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

}  // namespace sigparam
