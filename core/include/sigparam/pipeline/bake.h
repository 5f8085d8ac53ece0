// The whole bake as one call: load the target mesh and the signal source, build charts, compute the
// per-face tensors, parameterize, pack, bake the texture, evaluate, and return the three artifacts.
// The CLI's local `sigparam bake` and the server's workers both call this.
#pragma once

#include "sigparam/pipeline/bake_types.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam {

// Subvertices per least-squares quadratic of the bake's tensors (TensorOptions::fit_points; the
// paper's 15 amplifies the kinks of shot signals, docs/RESULTS.md "Fit size").
inline constexpr int kBakeFitPoints = 40;
// The subdivision at whose subfaces' centroids the bake fits them for a signal shot from a signal
// mesh (TensorOptions::fit_levels): one 1-to-4 split, 4 fits per face instead of the paper's 64.
// Each 40-point fit spans most of the face and its neighbours, so the 64 fits shared most of their
// points: fandisk-low's SAE at 256 and 512 moved −3.7 % to −0.2 %, and the 75k-face mushroom-l2
// at 2048 took 11.9 s instead of 16.4 s (docs/BENCHMARKS.md "Four fits per face"). A
// signal that is the target's own attribute keeps the 64: its creases are split vertices, whose
// jump the shared samples on an edge carry, and there the 64 fits near the edges measured better
// (2CylinderEngine at 1024: utilization 0.62 against 0.51, SAE 2 % lower, packing twice as fast).
inline constexpr int kBakeShotFitLevels = 1;
// Targets of fewer faces keep the 64 fits: there the fits cost little (lion-head's 2,962 faces:
// 0.37 s), and a coarse mesh's faces each carry more of the signal's variation, which four fits
// follow less well (a coarse test surface's H̃ moved 8 %; lion-head at 128² with four fits measured
// 0.017187 on the second sample set, above the 0.0171 of issue 17, against 0.016564).
inline constexpr int kBakeShotFitLevelsMinFaces = 8192;

// INVALID_ARGUMENT naming the field (RESOURCE_EXHAUSTED for a size over max_size) when `options`
// cannot be baked; bake() calls it first, the server when a job is submitted.
Status validateBakeOptions(BakeOptions const& options);

// Validates options (INVALID_ARGUMENT naming the field), then runs every stage. Progress stages:
// "load", "signal", "charts", "tensors", "param", "pack", "tune" (with tune_stretch_fraction),
// "bake", "eval".
Result<BakeOutputs> bake(BakeInputs const& inputs, BakeOptions const& options,
                         ProgressCallback const& progress = {});

}  // namespace sigparam
