// Measured signal approximation error (docs/FORMAT.md §6; the paper's §6): the texture's bilinear
// reconstruction compared with the true signal at points distributed uniformly by area.
#pragma once

#include <functional>

#include <cstdint>
#include <vector>

#include "sigparam/image/image.h"
#include "sigparam/mesh/mesh.h"
#include "sigparam/mesh/tangents.h"
#include "sigparam/signal/signal.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct SaeOptions {
  int64_t samples = 200000;  // number of sample points; default 200000
  uint64_t seed = 1;         // PRNG seed (splitmix64); default 1
  int threads = 1;           // worker threads; the result does not depend on it; default 1
  bool breakdown = false;    // also fill SaeResult::bands; default false
  bool per_face = false;     // also fill SaeResult::face_error; default false
  // The texture holds tangent-space normals (docs/FORMAT.md §4): each decoded reconstruction m is
  // compared as tangentToObject(renderedFrame(result, face, bary), m) (mesh/tangents.h), the normal a
  // renderer shades with, built from the result's NORMAL and TANGENT; default false.
  bool tangent_space = false;
  // With tangent_space: the frame rule of the decoding (default three.js's, the bake's).
  FrameRule frame = FrameRule::kThreeJs;
};

// Where the error is: the samples grouped by the distance from their texture position to the nearest
// edge of their triangle, in texels (texel-proportional coordinates u*W, v*H), and by that edge's
// kind. A chart-border edge has no triangle on its other side with the same two vertices, vertices
// with equal position and UV counting as one (a UV seam or a boundary of the mesh); an interior edge
// is shared by two triangles of one chart. Only the sample's own triangle's edges are considered. Across an interior edge the signal's texture-space gradient jumps whenever
// the surface folds there or the two triangles' maps differ (a piecewise-linear UV map of a
// piecewise-flat mesh), which bilinear reconstruction cannot follow; the paper's Taylor model (and
// so the predicted SAE) assumes a smooth signal and leaves these kinks and the chart borders out.
struct SaeBand {
  bool border = false;        // the nearest edge is a chart border (else an interior edge)
  double min_distance = 0;    // samples with min_distance <= distance < max_distance (texels)
  double max_distance = 0;    // +infinity for the last band
  double area_fraction = 0;   // fraction of the samples (= of the surface area) in the band
  double error_share = 0;     // the band's share of the total squared error (0 when it is 0)
  double rms = 0;             // RMS error of the band's samples (0 when empty)
};

// Upper distance bounds of the bands of SaeResult::bands, in texels (the last one is +infinity).
inline constexpr double kSaeBandEdges[] = {0.5, 1.0, 2.0};

struct SaeResult {
  double rms = 0;       // sqrt(mean |reconstruction - truth|^2), signal units
  double max = 0;       // max |reconstruction - truth| over the samples
  int64_t samples = 0;  // number of samples used
  // With SaeOptions::breakdown: 8 bands, interior edges first, then chart borders, each in
  // increasing distance [0, 0.5), [0.5, 1), [1, 2), [2, inf). Empty otherwise.
  std::vector<SaeBand> bands;
  // With SaeOptions::breakdown: the share of the total squared error carried by the worst
  // kSaeWorstFractions of the samples (at least one sample each): how much a few hot spots (for
  // example a fold of a scan, where the signal turns by 90° inside one triangle) dominate the RMS.
  std::vector<double> worst_shares;
  // With SaeOptions::per_face: per face of the mesh, the Monte-Carlo estimate of its integrated
  // squared error ∫_f |error|² dA (its samples' squared errors · total area / samples; Σ = rms² · area),
  // and its number of samples.
  std::vector<double> face_error;
  std::vector<int64_t> face_samples;
};

// The sample fractions of SaeResult::worst_shares: the worst 0.01 %, 0.1 % and 1 %.
inline constexpr double kSaeWorstFractions[] = {1e-4, 1e-3, 1e-2};

// The sample points of measureSae: face chosen by the area CDF (binary search of r * total area),
// barycentrics (1 - sqrt(r1), sqrt(r1) * (1 - r2), sqrt(r1) * r2); r, r1, r2 successive doubles of
// a splitmix64 stream seeded with `seed` (53-bit mantissas in [0, 1)). Faces of zero area are never
// chosen. Precondition: surfaceArea(mesh) > 0.
std::vector<SurfacePoint> samplePointsByArea(Mesh const& mesh, int64_t count, uint64_t seed);

// docs/FORMAT.md §6 SAE of `texture` (normalized channel values, decoded with `encoding`) on `result`:
// reconstruction = bilinear(texture, uv) at the point's UV (interpolated from its face's UVs),
// truth = truth.evaluate(face, bary) at the same point, error = Euclidean norm over
// truth.channels() of the decoded difference (texture channel k holds signal channel k; a decoded
// normal is not renormalized). Errors: INVALID_ARGUMENT when the mesh has no UVs / faces / area,
// the texture has fewer channels than the signal or is empty, the encoding does not fit, samples
// < 1; CANCELLED when tick(fraction of the samples done) returns false.
Result<SaeResult> measureSae(Mesh const& result, Image const& texture,
                             SignalEncoding const& encoding, Signal const& truth,
                             SaeOptions const& options = {},
                             std::function<bool(double)> const& tick = {});
// The same for a result of several atlases (BakeOptions::atlas_per "material"): face f is
// reconstructed from textures[face_texture[f]], and its breakdown bands count that texture's texels.
// One sample stream over the whole surface, so the RMS is the area-weighted one over every atlas.
// INVALID_ARGUMENT also when face_texture has another size than the faces or an index out of range.
Result<SaeResult> measureSae(Mesh const& result, std::vector<Image const*> const& textures,
                             std::vector<int> const& face_texture, SignalEncoding const& encoding,
                             Signal const& truth, SaeOptions const& options = {},
                             std::function<bool(double)> const& tick = {});

}  // namespace sigparam
