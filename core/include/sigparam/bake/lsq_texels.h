// Least-squares texels (docs/ARCHITECTURE.md "Pipeline"): the texel values that minimize the L2
// error of the bilinear reconstruction (docs/FORMAT.md §3) over the surface, instead of point
// samples at texel centres.
//
// For each channel k of the encoded signal c_k = encodeChannel(g_k) (the values stored: affine per
// channel for normals and attributes, so the encoded and the signal-space problems have one
// minimizer; for an sRGB colour map the solve is in the encoded values, not in linear light), the
// texels T touched by a chart's bilinear footprint minimize
//
//   Σ_p w_p (bilinear(T)(u_p) − c_k(p))²  +  μ · ā · Σ_rows,cols (T_{t−1} − 2 T_t + T_{t+1})²,
//
// p the quadrature points: the centroids of an L×L subdivision of every face (L chosen so that each
// subtriangle covers at most 1/density of a texel in UV, quadratureDensity), w_p = (the face's 3-D area) / L², so the sum is
// the surface integral of the squared error the SAE (docs/FORMAT.md §6) samples at other points
// (or, with LsqTexelOptions::lattice, the subvertices of a face's lattice).
// The second term is a small smoothness term (μ = smoothness, ā = the mean data weight per texel)
// on second differences along rows and columns, taken only over three texels that one chart alone
// touches (with smooth_shared, also over three that several charts all touch: stacked islands of
// an artist's layout, --uv keep): it vanishes on any function bilinear in texture space (so such a signal is reproduced
// exactly) and keeps texels that the data barely constrain (a footprint corner clipped by the chart
// border) close to their neighbours' trend. Texels no footprint touches keep their value (the
// gutter fill of bakeTexture), which is also the warm start of the solve.
//
// The normal equations have a 5×5 stencil (a footprint spans 2×2 texels; a second difference 3):
// they are solved per channel by conjugate gradients with a Jacobi preconditioner, from the
// image's values, to a relative residual of `tolerance`. Values are clamped to [0, 1] afterwards
// (quantization is encodePng's). Deterministic whatever `threads`: the points are accumulated in
// face order, and every reduction of the solve sums fixed blocks in order.
#pragma once

#include "sigparam/image/image.h"
#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct LsqTexelOptions {
  // Quadrature density in UV, subtriangles per texel of area: points_per_texel (≥ 1) at least,
  // raised towards max_points_per_texel while the whole quadrature stays within quadrature_points
  // (quadratureDensity). The denser quadrature is a closer approximation of the surface integral,
  // which the SAE's points measure: at 128² (16-bit) 16 points per texel measured 5 % (lion-head)
  // and 13 % (fandisk) below 4 (docs/RESULTS.md "Least-squares texels"); at 1024² the budget keeps
  // the cost of 4.
  double points_per_texel = 4;
  double max_points_per_texel = 16;
  double quadrature_points = 1 << 20;
  // μ above, ≥ 0. 0.001 measured best of 0, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 0.1 on fandisk,
  // lion-head and mushroom at 128 and 256 (16-bit): 0 leaves weakly held texels wild (SAE 2×
  // point sampling's), 0.01 smooths across creases (fandisk 3 % worse than point sampling).
  double smoothness = 0.001;
  int max_iterations = 500;     // conjugate-gradient iterations per channel
  // Relative residual norm at which the solve stops: against 1e-10, 1e-7 changes fandisk's SAE at
  // 256² by 0.002 % (0.0022743 both) and its bake stage takes 0.26 s instead of 0.30 s.
  double tolerance = 1e-7;
  int threads = 1;              // the result does not depend on it
  // 0 (default): the solution is left unquantized (encodePng rounds each texel to the nearest
  // level). 8 or 16: the values are chosen among the levels of that many bits instead — each
  // texel's rounded value, then sweeps in texel order that move one texel one level up or down
  // wherever that lowers the objective above (at most kQuantizationSweeps, until none does), so
  // that the rounding errors of neighbouring texels partly cancel in the bilinear reconstruction
  // rather than adding up. Deterministic (sequential per channel).
  int quantize_bits = 0;
  // true: the smoothness term also covers three texels in a row that several charts all touch
  // (stacked islands share texels, --uv keep / repack); false (default): only texels of one chart,
  // so that neighbouring charts with different signals are never smoothed together.
  bool smooth_shared = false;
  // 0 (default): every face takes the centroids above. N > 0 (a power of two): a face whose L is at
  // most N takes instead the (n + 1)(n + 2)/2 subvertices of its n-fold subdivision, n the first
  // power of two ≥ L (so n divides N), each weighted by a third of the 3-D area of the
  // subtriangles it is a corner of (exact for a signal linear on each subtriangle, as the
  // centroids are; subtriangles no larger than the L × L centroids', though fewer points, as a
  // face's boundary points are shared with its neighbours). These are points of the lattice where
  // the tensors sampled the signal (metric/face_tensors.h LatticeSamples), so a signal that keeps
  // those samples (metric/lattice_signal.h) answers them without evaluating.
  int lattice = 0;
};
inline constexpr int kQuantizationSweeps = 8;

// The quadrature density `options` give for `mesh` at width × height: quadrature_points over the
// faces' total area in texels, clamped to [points_per_texel, max(points_per_texel,
// max_points_per_texel)].
double quadratureDensity(Mesh const& mesh, int width, int height, LsqTexelOptions const& options);

// Replaces the values of every texel a face's bilinear footprint touches in `image` (width ×
// height × signal.channels() encoded values, e.g. bakeTexture's output, which is the warm start
// and stays for the other texels) by the least-squares solution above. `mesh` has UVs (seams as
// duplicated vertices; a chart is a set of faces connected through shared vertex indices).
// Progress: stage "bake", fraction in [0, 1] of this step. INVALID_ARGUMENT for a mesh without
// UVs, an image that does not match the signal, or bad options; CANCELLED when progress returns
// false.
Status solveLeastSquaresTexels(Mesh const& mesh, Signal const& signal, SignalEncoding const& encoding,
                               Image& image, LsqTexelOptions const& options,
                               ProgressCallback const& progress = {});

}  // namespace sigparam
