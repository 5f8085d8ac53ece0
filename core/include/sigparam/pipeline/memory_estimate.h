// The peak resident memory of one bake, estimated from its sizes before the heavy stages run, so
// that a bake that cannot fit is refused with RESOURCE_EXHAUSTED instead of being killed. The
// coefficients are measured peaks (GNU time's maximum RSS, docs/BENCHMARKS.md "Memory"): per target
// face (mesh, charts, H̃, the optimizer's state), per source face (the shot mesh and its BVH) and
// per texel (the texture in doubles, the raster, the PNG), summed although the stages' peaks do not
// all coincide, so the estimate is an upper bound (measured peaks are 65–100 % of it).
#pragma once

#include <cstdint>

#include "sigparam/pipeline/bake_types.h"
#include "sigparam/util/status.h"

namespace sigparam {

inline constexpr int64_t kBakeBaseBytes = 32LL << 20;
inline constexpr int64_t kBakeBytesPerFace = 2300;
inline constexpr int64_t kBakeBytesPerSourceFace = 260;
inline constexpr int64_t kBakeBytesPerTexel = 44;
// --tune-stretch-fraction keeps the best try's texture beside the one being baked.
inline constexpr int64_t kBakeTuneBytesPerTexel = 24;
// --texels lsq: the normal equations' 13-tap stencil, the right-hand sides and the solver's vectors
// per texel a footprint touches (bake/lsq_texels.h), counted for every texel.
inline constexpr int64_t kBakeLsqBytesPerTexel = 160;
// --texels lsq: the quadrature's blocks in flight (two sets of 4 blocks of 4,096 points, each with
// its signal, footprint and encoded values: about 5 MB whatever the thread count) and the
// signal's own scratch while it evaluates them, counted as before the blocks shrank (38 MB).
inline constexpr int64_t kBakeLsqBaseBytes = 40LL << 20;
// --texels lsq: the tensors' samples kept for its quadrature (metric/face_tensors.h
// LatticeSamples, keepsLatticeSamples below), per map at most kBakeMaxLatticeSampleBytes.
inline constexpr int64_t kBakeMaxLatticeSampleBytes = 24LL << 20;

// The bytes of the samples the tensors keep (TensorOptions::keep_samples) for a target of `faces`
// faces and a signal of `channels`: each face's subvertices (45 at the default subdivision_levels 3,
// which the bake keeps) with their
// index and values, counted per face (a shared subvertex is stored once, so this is a bound).
int64_t latticeSampleBytes(int64_t faces, int channels);

// Whether a bake keeps the tensors' samples for its least-squares texels (pipeline/bake.cpp
// bakePng, LsqTexelOptions::lattice): its size is fixed (no --target-sae search) and takes
// least-squares texels, the signal is shot from a signal mesh (`shot`: continuous across the
// target's faces that share a position, as metric/lattice_signal.h requires, which a vertex
// attribute split at hard edges or a texture across its seams is not), and the samples take at
// most kBakeMaxLatticeSampleBytes. Each map and each atlas of a bake decides for itself.
bool keepsLatticeSamples(BakeOptions const& o, int64_t faces, int channels, bool shot);

// Each map of BakeOptions::maps beyond the first keeps its tensors (H̃, IMT, edge gradients) per
// face and its PNG per texel while the maps are baked one after another.
inline constexpr int64_t kBakeBytesPerFacePerMap = 300;
inline constexpr int64_t kBakeBytesPerTexelPerMap = 3;

// One atlas per material (BakeOptions::atlas_per): the final measurement of the whole result holds
// every atlas's texture decoded (doubles, up to 4 channels) at once.
inline constexpr int64_t kBakeBytesPerTexelPerAtlas = 32;

// faces: the target's triangles; source_faces: the signal mesh's (0 without one); size: texels per
// side; maps: the number of maps in the atlas; atlases: the number of atlases (one per material).
int64_t estimateBakeBytes(int64_t faces, int64_t source_faces, int size, bool tune, bool lsq = false, int maps = 1,
                          int atlases = 1);

// The number of maps of a bake: 1, or the entries of BakeOptions::maps.
int mapCount(BakeOptions const& o);

// OK when o.max_memory_bytes is 0 or the estimate fits in it; RESOURCE_EXHAUSTED naming the
// estimate, its parts and the limit otherwise.
Status checkBakeMemory(int64_t faces, int64_t source_faces, int size, BakeOptions const& o, int atlases = 1);

}  // namespace sigparam
