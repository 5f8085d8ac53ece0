#include "sigparam/util/allocator.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace sigparam {

bool configureAllocator() {
#if defined(__GLIBC__)
  // mallopt returns 1 on success. Setting either also stops glibc adapting them on its own.
  bool const mmap_ok = mallopt(M_MMAP_THRESHOLD, static_cast<int>(kMmapThreshold)) == 1;
  bool const trim_ok = mallopt(M_TRIM_THRESHOLD, static_cast<int>(kTrimThreshold)) == 1;
  return mmap_ok && trim_ok;
#else
  return false;
#endif
}

}  // namespace sigparam
