// Scale-invariant chart energies with analytic gradients: L2 geometric stretch (Sander et al. 2001),
// piecewise-constant signal IMT (Sander et al. 2002) and the piecewise-linear metric of the paper
// (§4.1, §4.3; docs/ARCHITECTURE.md "The metric").
//
// Per face f with texture edge matrix U = [u1−u0 | u2−u0] and J = X·U⁻¹ (texture → canonical):
//   stretch   s_f = A_f·tr(JᵀJ)                     E_s   = (Σ s_f) · Σ areaUV
//   constant  c_f = tr(Jᵀ·IMT_f·J)                  E_c   = (Σ c_f) · Σ areaUV
//   linear    R_f = ¼·welsum(Q(J)·H̃_f·Q(J)ᵀ)        E_lin = (Σ R_f) · (Σ areaUV)²
// with Q and welsum exactly as in docs/ARCHITECTURE.md "The metric". The derivative of R_f is taken through Q: with
// K = ∂R_f/∂Q = ½·W·Q·H̃ (W the symmetric welsum weight matrix, welsum(M) = tr(W·M)) and ∂Q/∂J in closed
// form, then ∂/∂U = −Jᵀ·(∂/∂J)·U⁻ᵀ.
#pragma once

#include <Eigen/SparseCore>

#include "sigparam/param/chart_problem.h"

namespace sigparam {

// How the signal and stretch terms are combined into the optimized objective.
struct EnergyOptions {
  // λ: weight of the normalized stretch term in the signal metrics (ignored for kStretch). Default 0.
  double stretch_fraction = 0;
  // Divisor of the signal energy (E_c or E_lin). Default 1 (raw energy).
  double signal_reference = 1;
  // Divisor of the stretch energy. Default 1 (raw energy).
  double stretch_reference = 1;
};

// The raw terms at one UV configuration.
struct EnergyTerms {
  double signal = 0;     // E_c or E_lin (0 for kStretch)
  double stretch = 0;    // E_s (computed for kStretch, or when stretch_fraction != 0)
  double objective = 0;  // what chartEnergy returns
  double uv_area = 0;    // Σ areaUV (signed)
};

// Objective:
//   kStretch:             E_s / stretch_reference
//   kConstant, kLinear:   E_sig / signal_reference + λ · E_s / stretch_reference
// uv: #V by 2. Returns +infinity when any face has det U <= 0 (not an embedding); then the gradient is
// left unspecified. gradient (optional): resized to #V by 2, ∂objective/∂uv. terms (optional): filled.
// Preconditions (asserted): problem valid for `metric` (validateChartProblem).
double chartEnergy(ChartProblem const& problem, MatrixX2d const& uv, ParamMetric metric,
                   EnergyOptions const& options, MatrixX2d* gradient = nullptr,
                   EnergyTerms* terms = nullptr);

// Raw metric energy (E_s, E_c or E_lin) without the stretch term: what the atlas compares between
// rotations of a chart (E_lin depends on the orientation; E_s and E_c do not).
double chartMetricEnergy(ChartProblem const& problem, MatrixX2d const& uv, ParamMetric metric);

// EnergyOptions normalized at reference_uv: both terms equal 1 there (a term that is 0 or not finite
// at the reference keeps reference 1). This is how parameterizeChart normalizes (at the stretch
// optimum), exposed so a caller can reproduce its objective.
EnergyOptions normalizedEnergyOptions(ChartProblem const& problem, MatrixX2d const& reference_uv,
                                      ParamMetric metric, double stretch_fraction);

// Positive semi-definite proxy of the objective's Hessian for (quasi-)Newton steps: the Σ areaUV factors
// are frozen at their current values and each face's term is differentiated twice (central differences
// of its analytic gradient in the 4 entries of U), then projected onto the PSD cone by clamping its
// eigenvalues at 0 (as in projected Newton, Teran et al. 2005). H: #V·2 square, variables interleaved
// (u0, v0, u1, v1, ...), plus a tiny diagonal shift for the translation null space. Returns false when
// uv is not an embedding.
bool chartHessianProxy(ChartProblem const& problem, MatrixX2d const& uv, ParamMetric metric,
                       EnergyOptions const& options, Eigen::SparseMatrix<double>* H);

}  // namespace sigparam
