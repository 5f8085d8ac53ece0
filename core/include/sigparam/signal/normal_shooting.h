// Transfer of a high-resolution mesh's vertex attribute onto a target mesh by normal shooting, the
// exact rule of docs/FORMAT.md §5 (the signal's truth against which results are measured).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"
#include "sigparam/signal/signal_spec.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct ShootingOptions {
  // D = max_distance_fraction × diagonal of the high mesh's bounding box (docs/FORMAT.md §5). Default 0.05.
  double max_distance_fraction = 0.05;
  // >= 0: D itself, in the meshes' units, instead of the fraction (a baker's cage distance). Default
  // -1 (the fraction).
  double max_distance = -1;
  // Worker threads of evaluateMany (1 = the calling thread only; 0 = hardware concurrency). Results do
  // not depend on it. Default 1.
  int threads = 1;
};

// The signal `spec` of `high` seen from `target` (docs/FORMAT.md §5):
//  1. at p = Σ bary_i·V(F(face,i)) the direction n = Σ bary_i·N_i, N the area-weighted vertex normals of
//     the position-welded target (areaWeightedVertexNormals; any NORMAL of the target is ignored); bary
//     may lie slightly outside the triangle (gutter extrapolation): p and n are the same affine
//     combination;
//  2. the line p + t·n/|n| is intersected with the high mesh's non-degenerate triangles; the hit with the
//     smallest |t| (the nearer of the first hits along +n and −n, +n on a tie) is taken if |t| <= D;
//  3. otherwise, or where n is zero, the closest point of the high surface to p;
//  4. the value is the high mesh's per-vertex value interpolated barycentrically in the triangle found:
//     normal: NORMAL (angle-weighted welded normals when absent), each vertex normal and the result
//     renormalized to unit length; color: r, g, b of COLOR_0; attribute: every component.
// A bounding-volume hierarchy (binned SAH) over the high mesh answers both queries. The signal copies
// what it needs: target and high need not outlive it. evaluate / evaluateMany are thread-safe.
// INVALID_ARGUMENT: the high mesh lacks the attribute (naming it and "high-resolution mesh"), has no
// non-degenerate triangle, or max_distance_fraction is negative / not finite; the target has no faces.
Result<std::unique_ptr<Signal>> makeShotSignal(Mesh const& target, Mesh const& high,
                                               SignalSpec const& spec,
                                               ShootingOptions const& options = {});

// The same shot reading `values` (given on `high`'s faces) at the point found instead of a vertex
// attribute (steps 1–3 as above; step 4 is values->at(face, bary)), encoded as `encoding`. For a
// textured source (signal/texture_signal.h). INVALID_ARGUMENT as above, or for null values.
Result<std::unique_ptr<Signal>> makeShotSignal(Mesh const& target, Mesh const& high,
                                               std::shared_ptr<SurfaceValues const> values,
                                               SignalEncoding const& encoding, ShootingOptions const& options = {});

// How well a target and its high-resolution mesh pair up (docs/FORMAT.md §5): at the given points of
// the target, how often the shot found no hit within D (and fell back to the closest point), and
// the distribution of the distance from each point to the point its value came from.
inline constexpr double kShotQuantiles[] = {0.5, 0.9, 0.99, 1.0};
struct ShotStatistics {
  int64_t points = 0;
  int64_t missed = 0;     // points without a hit within `bound`
  double bound = 0;       // D
  std::vector<double> distance_quantiles;  // at kShotQuantiles (the last is the largest)
  double missedShare() const { return points > 0 ? double(missed) / double(points) : 0.0; }
};

// shot must come from makeShotSignal (else INVALID_ARGUMENT). Deterministic for any thread count.
Result<ShotStatistics> shotStatistics(Signal const& shot, std::vector<SurfacePoint> const& points, int threads = 1);

}  // namespace sigparam
