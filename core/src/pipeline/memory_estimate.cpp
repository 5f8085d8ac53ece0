#include "sigparam/pipeline/memory_estimate.h"

#include <cstdio>
#include <string>

namespace sigparam {

int64_t estimateBakeBytes(int64_t faces, int64_t source_faces, int size, bool tune, bool lsq) {
  int64_t const texels = static_cast<int64_t>(size) * size;
  return kBakeBaseBytes + kBakeBytesPerFace * faces + kBakeBytesPerSourceFace * source_faces +
         (kBakeBytesPerTexel + (tune ? kBakeTuneBytesPerTexel : 0) + (lsq ? kBakeLsqBytesPerTexel : 0)) * texels;
}

namespace {
std::string mib(int64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f MiB", static_cast<double>(bytes) / (1 << 20));
  return buf;
}
}  // namespace

Status checkBakeMemory(int64_t faces, int64_t source_faces, int size, BakeOptions const& o) {
  if (o.max_memory_bytes <= 0) return Status::ok();
  int64_t const need = estimateBakeBytes(faces, source_faces, size, o.tune_stretch_fraction, leastSquaresTexels(o));
  if (need <= o.max_memory_bytes) return Status::ok();
  return resourceExhausted("this bake needs about " + mib(need) + " (" + std::to_string(faces) + " faces, " +
                           std::to_string(source_faces) + " source faces, " + std::to_string(size) + "x" +
                           std::to_string(size) + " texels), more than the limit of " +
                           mib(o.max_memory_bytes) + " per job; use a smaller --size or fewer faces");
}

}  // namespace sigparam
