// One-chart parameterization (paper §5): initial bijective embedding (Floater mean-value / Tutte),
// free-boundary geometric-stretch optimization (Sander et al. 2001), then signal-specialized optimization
// of the chosen metric plus a fraction of stretch (paper §6; Sander et al. 2002). Every stage keeps an
// embedding (see injective_descent.h) and the result is validated before it is returned.
//
// Normalization of the signal metrics (kConstant, kLinear): objective = E_sig/E_sig(u*) + λ·E_s/E_s(u*),
// u* the stretch-optimized UVs. Both terms are dimensionless and equal 1 at u*, so the same λ means the
// same trade-off ("accept 1% more stretch for λ⁻¹·1% ... less signal error") whatever the mesh scale,
// signal amplitude or channel count: this is why one default λ works across models (paper §6 notes that
// an unnormalized fraction "varies from model to model"). A chart whose signal energy is 0 at u* (flat
// signal) is optimized for stretch only.
//
// Multilevel (ParamOptions::multilevel): a continuation in λ. The signal stage is run first with a large
// stretch fraction (λ·f^k, k = levels−1 … 0, f = level_factor), each level starting from the previous optimum, so the
// chart moves from the stretch optimum to the signal optimum through a sequence of nearby minima instead
// of jumping there in one descent. Charts of hierarchy_min_faces faces and more run it on the
// coarsest level of the paper's multiresolution hierarchy instead, and the finer levels coarse to
// fine (chart_hierarchy.h); tests/core/param compare both with the flat descent.
#pragma once

#include "sigparam/param/chart_energy.h"
#include "sigparam/param/chart_hierarchy.h"
#include "sigparam/param/chart_problem.h"
#include "sigparam/param/injective_descent.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct ParamOptions {
  ParamMetric metric = ParamMetric::kLinear;  // energy of the signal stage; default kLinear
  // λ: weight of normalized stretch added to the signal metric (see the normalization above).
  // < 0 (default): defaultStretchFraction(metric). Measured (linear metric, analytic
  // signal with H̃ = 0 on half of the chart, final E_s / E_s(u*) on nefertiti-low | mushroom-low; worst
  // flat face's texel density vs the mean):
  //   λ = 0: 1e19 | 1e18, 5e-12 (degenerate)    λ = 0.001: 13.8 | 15.7, 0.04
  //   λ = 0.01: 3.9 | 4.0, 0.14                  λ = 0.1: 1.66 | 1.66, 0.36      λ = 1: 1.12 | 1.11, 0.56
  // while E_sig / E_sig(u*) was 0.23 | 0.19 at λ = 0.01 and 0.30 | 0.27 at λ = 0.1: the same λ gives
  // the same trade-off on both models. Smaller λ buys lower signal energy with more distortion.
  double stretch_fraction = -1;
  bool multilevel = true;          // λ continuation before the final signal stage; default true
  int levels = 3;                  // continuation levels including the final one; default 3
  // λ ratio between consecutive levels; default 4 (levels λ·16, λ·4, λ). With the defaults of
  // defaultStretchFraction, 16 (levels from 256·λ) ended 0.04 % above the single-level objective on
  // mushroom-low's linear chart; 4 is at or below it for mushroom-low and nefertiti-low, linear and
  // constant (test_core_param ParameterizeChart.MultilevelReachesNoHigherEnergyThanSingleLevel).
  double level_factor = 4;
  int stretch_iterations = 500;    // max L-BFGS iterations of the stretch stage; default 500
  int signal_iterations = 1000;    // max L-BFGS iterations of the final signal level (intermediate
                                   // multilevel levels get a quarter each); default 1000
  // Use the PSD Hessian proxy (chartHessianProxy, damped) as the optimizer's preconditioner instead of
  // the Laplacian. Default false: on lion-head-low it needed as many iterations as the Laplacian-
  // preconditioned L-BFGS (~900, the inversion bound limits the steps) at ~10× the cost per iteration.
  bool use_hessian = false;
  // Charts of at least this many faces run the signal stage on a multiresolution hierarchy
  // (chart_hierarchy.h, paper §5) built at the stretch optimum: the λ continuation on the coarsest
  // level, then every finer level at λ (up to signal_iterations each) from the coarser one's
  // solution, the chart itself last. 0 disables. Default 4000: the bundled models' charts are smaller
  // and keep the results they were measured with; at 2000, fandisk's 3,020-face chart made its SAE at
  // 256² 3.2 % higher (docs/BENCHMARKS.md "Multiresolution").
  int hierarchy_min_faces = 4000;
  HierarchyOptions hierarchy;
  // Where a finer level starts, from its UVs at the stretch optimum (0) to the coarser level's
  // solution prolonged (1); then the prolongation's hot spots are relaxed, and the start moves back
  // toward the stretch optimum as far as it must to be an embedding. Default 1. A finer level started
  // at the coarser solution often stops within a few iterations, where the boundary clearance
  // (DescentOptions::min_boundary_clearance) already holds the coarser one, and ends at a higher
  // objective than the flat descent (+9.5 % and +22 % on 144k- and 36k-face charts), but the
  // measured SAE was within 0.3 % of the flat descent's on every chart measured, and 0.5 gave no
  // better SAE at three times the cost.
  double hierarchy_step = 1;
  DescentOptions descent;          // optimizer settings (max_iterations is overridden per stage)
  // Optional start (#V by 2). If it is not a valid embedding (flipped, degenerate or overlapping) the
  // Tutte embedding is used instead and ChartParamResult::used_fallback is set. Default: empty.
  MatrixX2d initial_uv;
  // UVs are returned scaled so that Σ areaUV = Σ area3D and centred at the origin. Default true.
  bool normalize_scale = true;
};

// The default λ of each metric: 0.005 for kLinear, 0.05 for kConstant (0 for kStretch, which has no
// signal term). Chosen by measured SAE: `scripts/results.py --stretch-fractions` bakes lion-head,
// mushroom and fandisk at every size of docs/RESULTS.md for λ in {0.001 … 0.1}; these two values have
// the lowest SAE over all of them relative to the best λ of each model and size (geometric mean
// 1.025× for both; docs/RESULTS.md "Stretch fraction"). The linear metric
// wants ten times less stretch than the constant one: the paper (§6) also finds that the fraction
// needed depends on the metric and that it matters for the SAE.
double defaultStretchFraction(ParamMetric metric);

// The λ a parameterization with ParamOptions::stretch_fraction = `requested` uses: 0 for kStretch
// (no signal term), defaultStretchFraction(metric) when `requested` < 0, else `requested`.
double effectiveStretchFraction(ParamMetric metric, double requested);

struct ChartParamResult {
  MatrixX2d uv;                 // #V by 2, a valid embedding (all faces counter-clockwise)
  double energy = 0;            // raw metric energy of options.metric at uv (E_s, E_c or E_lin)
  double stretch_energy = 0;    // raw E_s at uv
  double objective = 0;         // the optimized (normalized) objective at uv
  double initial_energy = 0;    // raw metric energy at the initial embedding
  double stretch_optimum_energy = 0;  // raw metric energy after the stretch stage (the normalizer)
  EnergyOptions energy_options; // normalization used: chartEnergy(problem, uv, metric, it) == objective
  int iterations = 0;           // total L-BFGS iterations of all stages
  bool used_fallback = false;   // options.initial_uv was invalid and Tutte was used
};

// Parameterizes one chart. Progress.energy is the current stage's normalized objective (the stretch
// stage is normalized to 1 at the initial embedding, the signal stages as described above, with the
// level's λ), Progress.iteration counts L-BFGS iterations over all stages. Errors: kInvalidArgument (bad problem or not a disk), kCancelled (the
// callback returned false; reported every iteration as Progress{"param", fraction, iteration, energy}),
// kInternal (no valid embedding could be built: e.g. degenerate 3-D geometry).
// Deterministic: same input → bit-identical output.
Result<ChartParamResult> parameterizeChart(ChartProblem const& problem, ParamOptions const& options,
                                           ProgressCallback const& progress = {});

}  // namespace sigparam
