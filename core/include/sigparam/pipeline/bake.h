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

// INVALID_ARGUMENT naming the field (RESOURCE_EXHAUSTED for a size over max_size) when `options`
// cannot be baked; bake() calls it first, the server when a job is submitted.
Status validateBakeOptions(BakeOptions const& options);

// Validates options (INVALID_ARGUMENT naming the field), then runs every stage. Progress stages:
// "load", "signal", "charts", "tensors", "param", "pack", "tune" (with tune_stretch_fraction),
// "bake", "eval".
Result<BakeOutputs> bake(BakeInputs const& inputs, BakeOptions const& options,
                         ProgressCallback const& progress = {});

}  // namespace sigparam
