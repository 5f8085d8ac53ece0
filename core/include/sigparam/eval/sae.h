// Measured signal approximation error (shared/FORMAT.md §6; the paper's §6): the texture's bilinear
// reconstruction compared with the true signal at points distributed uniformly by area.
#pragma once

#include <cstdint>

#include "sigparam/bake/image.h"
#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct SaeOptions {
  int64_t samples = 200000;  // number of sample points; default 200000
  uint64_t seed = 1;         // PRNG seed (splitmix64); default 1
  int threads = 1;           // worker threads; the result does not depend on it; default 1
};

struct SaeResult {
  double rms = 0;       // sqrt(mean |reconstruction - truth|^2), signal units
  double max = 0;       // max |reconstruction - truth| over the samples
  int64_t samples = 0;  // number of samples used
};

// The sample points of measureSae: face chosen by the area CDF (binary search of r * total area),
// barycentrics (1 - sqrt(r1), sqrt(r1) * (1 - r2), sqrt(r1) * r2); r, r1, r2 successive doubles of
// a splitmix64 stream seeded with `seed` (53-bit mantissas in [0, 1)). Faces of zero area are never
// chosen. Precondition: surfaceArea(mesh) > 0.
std::vector<SurfacePoint> samplePointsByArea(Mesh const& mesh, int64_t count, uint64_t seed);

// FORMAT §6 SAE of `texture` (normalized channel values, decoded with `encoding`) on `result`:
// reconstruction = bilinear(texture, uv) at the point's UV (interpolated from its face's UVs),
// truth = truth.evaluate(face, bary) at the same point, error = Euclidean norm over
// truth.channels() of the decoded difference (texture channel k holds signal channel k; a decoded
// normal is not renormalized). Errors: INVALID_ARGUMENT when the mesh has no UVs / faces / area,
// the texture has fewer channels than the signal or is empty, the encoding does not fit, samples
// < 1.
Result<SaeResult> measureSae(Mesh const& result, Image const& texture,
                             SignalEncoding const& encoding, Signal const& truth,
                             SaeOptions const& options = {});

}  // namespace sigparam
