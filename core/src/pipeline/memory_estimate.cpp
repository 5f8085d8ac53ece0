#include "sigparam/pipeline/memory_estimate.h"

#include <algorithm>
#include <cstdio>
#include <string>

#include "sigparam/metric/face_tensors.h"

namespace sigparam {

int64_t estimateBakeBytes(int64_t faces, int64_t source_faces, int size, bool tune, bool lsq, int maps, int atlases) {
  int64_t const texels = static_cast<int64_t>(size) * size;
  int64_t const more = maps > 1 ? maps - 1 : 0;
  // The kept samples of each map (at most 4 channels), whether or not the bake keeps them.
  int64_t const lattice = lsq ? std::min(kBakeMaxLatticeSampleBytes, latticeSampleBytes(faces, 4)) * maps : 0;
  return kBakeBaseBytes + (lsq ? kBakeLsqBaseBytes : 0) + lattice + kBakeBytesPerFace * faces + kBakeBytesPerSourceFace * source_faces +
         (kBakeBytesPerTexel + (tune ? kBakeTuneBytesPerTexel : 0) + (lsq ? kBakeLsqBytesPerTexel : 0)) * texels +
         more * (kBakeBytesPerFacePerMap * faces + kBakeBytesPerTexelPerMap * texels) +
         (atlases > 1 ? atlases - 1 : 0) * kBakeBytesPerTexelPerAtlas * texels;
}

int64_t latticeSampleBytes(int64_t faces, int channels) {
  int64_t const n = int64_t(1) << TensorOptions{}.subdivision_levels;  // the bake's lattice
  return faces * ((n + 1) * (n + 2) / 2) * int64_t(sizeof(int) + sizeof(double) * size_t(channels));
}

bool keepsLatticeSamples(BakeOptions const& o, int64_t faces, int channels, bool shot) {
  return shot && o.target_sae <= 0 && leastSquaresTexels(o, o.size > 0 ? o.size : 512) &&
         latticeSampleBytes(faces, channels) <= kBakeMaxLatticeSampleBytes;
}

int mapCount(BakeOptions const& o) {
  int n = 1;
  for (char c : o.maps) n += c == ',';
  return o.maps.empty() ? 1 : n;
}

namespace {
std::string mib(int64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f MiB", static_cast<double>(bytes) / (1 << 20));
  return buf;
}
}  // namespace

Status checkBakeMemory(int64_t faces, int64_t source_faces, int size, BakeOptions const& o, int atlases) {
  if (o.max_memory_bytes <= 0) return Status::ok();
  int64_t const need =
      estimateBakeBytes(faces, source_faces, size, o.tune_stretch_fraction, leastSquaresTexels(o, size), mapCount(o), atlases);
  if (need <= o.max_memory_bytes) return Status::ok();
  return resourceExhausted("this bake needs about " + mib(need) + " (" + std::to_string(faces) + " faces, " +
                           std::to_string(source_faces) + " source faces, " + std::to_string(size) + "x" +
                           std::to_string(size) + " texels" + (atlases > 1 ? " in each of " + std::to_string(atlases) + " atlases" : std::string()) + "), more than the limit of " +
                           mib(o.max_memory_bytes) + " per job; use a smaller --size or fewer faces");
}

}  // namespace sigparam
