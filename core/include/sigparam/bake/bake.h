// Texture baking (docs/ARCHITECTURE.md "Pipeline"): the signal sampled at texel centres inside charts, a gutter
// filled by continuing the nearest chart triangle's signal past the border, the rest by
// nearest-texel dilation.
//
// Why extrapolation: bilinear reconstruction (docs/FORMAT.md §3) near a chart border mixes in
// texels whose centres lie outside the chart. Copying the nearest texel there ("Voronoi dilation")
// makes the reconstructed signal constant across the last half texel, a band of first-order error:
// on a smooth signal the SAE then falls ~2.8x (h^1.5) per doubling of the resolution instead of 4x
// (h^2). Continuing the chart's signal into the gutter keeps the reconstruction second-order up to
// the border. The default continues it linearly from inside the triangle (kLinear) rather than
// evaluating the signal past the border (kExtrapolate): chart borders follow creases, and past a
// crease the signal is the other side's (docs/RESULTS.md, "fandisk at 256").
#pragma once

#include <functional>

#include "sigparam/image/image.h"
#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam {

enum class GutterFill {
  // gutter texels: the chart side's signal continued linearly from the nearest point q of the
  // nearest chart triangle: g(q) + ∇g·(p − q), ∇g the gradient of the signal sampled at the corners
  // of a copy of the triangle scaled about q to about one texel (inside the triangle, so the
  // signal across a crease at the chart border is never sampled)
  kLinear,
  kExtrapolate,  // gutter texels: signal at the extrapolated point of the nearest chart triangle
  kNearest,      // gutter texels: copy of the nearest covered texel (the classic dilation)
};

// (Named TextureBakeOptions because sigparam::BakeOptions is the pipeline's option struct.)
struct TextureBakeOptions {
  int width = 512;   // texture width in texels; default 512
  int height = 512;  // texture height in texels; default 512
  // Gutter width in texels (Euclidean, texel-proportional coordinates u*W, v*H); default 2. With
  // kExtrapolate, every uncovered texel whose centre is within max(gutter, sqrt(2)) texels of a
  // chart triangle is extrapolated (sqrt(2) covers every texel a bilinear footprint of a chart
  // point touches). All other uncovered texels get the nearest filled texel's value (exact
  // Euclidean).
  int gutter = 2;
  GutterFill fill = GutterFill::kLinear;  // default kLinear
  // A gutter texel's extrapolated point (on the nearest face's plane, barycentrics outside the
  // triangle) is pulled back toward the nearest point of the triangle so that it lies at most
  // max_extrapolation x (the face's longest 3-D edge) from it: a far texel of a small face must not
  // explode, a thin sliver still extrapolates across its footprint; default 1.0.
  double max_extrapolation = 1.0;
  int threads = 1;       // worker threads; the image does not depend on it; default 1
  int max_size = 16384;  // larger width or height is RESOURCE_EXHAUSTED; default 16384
  // s in 1..8: a texel whose centre lies in a triangle holds the mean of the signal at the s × s
  // points ((i + (a + ½)/s)/W, (j + (b + ½)/s)/H) of its square instead of its centre's value, each
  // point on the triangle under it when that is the texel's or the one across one of its edges
  // inside the chart, else (past a chart border or across a vertex) clamped onto the texel's
  // triangle: a box filter, for signals finer than a texel (a source texture with more texels
  // than the target's). Gutter texels are as without it. Default 1.
  int supersample = 1;
};

// Bakes `signal` on `mesh` (#F by 3 faces, #V by 2 UVs in [0,1]^2, seams as duplicated vertices)
// into a width x height image with signal.channels() channels of normalized values
// c = encodeChannel(s, encoding, k) (not quantized: quantizeImage / encodePng do that).
// Texels whose centre lies in a face's UV triangle (the smallest face index on shared edges) hold
// the signal there. Signal evaluation is batched with evaluateMany.
// Errors: INVALID_ARGUMENT for a mesh without UVs or faces, bad sizes or encoding, non-finite UVs;
// CANCELLED when progress returns false (stage "bake").
Result<Image> bakeTexture(Mesh const& mesh, Signal const& signal, SignalEncoding const& encoding,
                          TextureBakeOptions const& options, ProgressCallback const& progress = {});

// For every texel index t: the source texel whose value it should copy, i.e. the nearest texel (by
// Euclidean distance between centres, exact) with is_source[t] true; -1 if there is none. Ties go
// to the source found first by a fixed scan (deterministic, whatever `threads`). O(W*H)
// (Felzenszwalb-Huttenlocher 2012). tick(fraction done) every block of 64 columns or rows;
// CANCELLED when it returns false.
Result<std::vector<int>> nearestSourceTexel(std::vector<char> const& is_source, int width, int height,
                                            int threads = 1, std::function<bool(double)> const& tick = {});

}  // namespace sigparam
