// Minimization of a chart energy over all UVs (boundary free) without ever leaving the space of
// embeddings: preconditioned L-BFGS (Nocedal & Wright, Alg. 7.4/7.5; preconditioner: the 3-D cotangent
// Laplacian with clamped weights) with
//   - the largest step before any triangle's signed area reaches 0 (a per-triangle quadratic in the
//     step length; Smith & Schaefer 2015, "Bijective parameterization with free boundaries"), of which
//     only a fraction is taken;
//   - Armijo backtracking;
//   - a boundary self-intersection test after each trial step (halve the step when it fails).
// The state is only ever replaced by a valid one, so the result is an embedding whenever the start is.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/SparseCore>

#include "sigparam/mesh/mesh.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct DescentOptions {
  int max_iterations = 1000;         // L-BFGS iterations; default 1000
  int memory = 8;                    // L-BFGS history pairs; default 8
  double step_fraction = 0.8;        // fraction of the inversion-free step bound taken; default 0.8
  double armijo = 1e-4;              // sufficient-decrease constant c1; default 1e-4
  int max_backtracks = 40;           // step halvings per iteration; default 40
  double relative_tolerance = 1e-8;  // stop when the mean relative decrease over `window` iterations
                                     // drops below this; default 1e-8
  int window = 5;                    // default 5
  bool precondition = true;          // Laplacian-preconditioned L-BFGS; default true
  bool check_boundary = true;        // reject steps that make the boundary self-intersect; default true
  // Reject steps that make a boundary vertex's exterior angle in UV (360° minus the sum of its corner
  // angles) smaller than this, or than its value at the start where that is smaller already. A
  // boundary closing onto itself at a vertex (a notch pressed shut by an anisotropic signal metric)
  // puts distant surface points next to each other in the texture, where bilinear filtering mixes
  // them. This keeps such notches open at their tip; it does not bound how close two longer stretches
  // of boundary may come. Enforced by rejecting steps (no barrier): a descent whose direction keeps
  // closing a vertex at its floor ends early. 0 disables. Default 30 (degrees).
  double min_boundary_angle_deg = 30;
  // Reject steps that lower the boundary clearance (embedding.h boundaryClearance, with this fraction)
  // when it is below 1: two stretches of boundary that are apart on the surface may not come closer
  // in UV than this fraction of sqrt(3-D area) (or than they are on the surface). Longer stretches
  // pressed together the way the angle floor stops at a vertex: on fandisk at 256 the linear metric
  // closed a 40-face strip chart onto itself, putting a crease's two sides in adjacent texels (the
  // worst sample's error 0.21). 0 disables. Default 0.03.
  double min_boundary_clearance = 0.03;
  // With a Hessian proxy (see minimizeInjective): refactor it every this many iterations and use it as
  // the L-BFGS initial inverse Hessian (1 = projected Newton with an L-BFGS correction). Default 10.
  int hessian_period = 10;
};

struct DescentResult {
  double energy = 0;     // at the returned UVs
  int iterations = 0;    // accepted steps
  int clearance_holds = 0;  // trial steps retried with the vertices of a closing pair held
};

// energy(uv, gradient*) returns the objective at uv (#V by 2) and, if gradient is non-null, fills it
// (#V by 2); +infinity (or NaN) marks an invalid configuration.
using ChartObjective = std::function<double(MatrixX2d const& uv, MatrixX2d* gradient)>;
// hessian(uv, H) fills a #V·2 square SPD matrix (variables interleaved u0, v0, u1, v1, ...) approximating
// the objective's Hessian at uv; returns false if it cannot.
using ChartHessian = std::function<bool(MatrixX2d const& uv, Eigen::SparseMatrix<double>* H)>;

// Minimizes `energy` from uv (in/out, must be a valid embedding of F with boundary loop `boundary`).
// V (#V by 3) gives the preconditioner's weights when no Hessian proxy is given: the clamped 3-D
// cotangent Laplacian (if options.precondition). With `hessian` (may be empty) the proxy is the
// initial inverse Hessian instead, refreshed every options.hessian_period iterations. Reports Progress{stage, fraction, iteration_offset+k,
// energy} after each iteration; returns kCancelled when the callback returns false (uv then holds the
// last valid state). Deterministic: single-threaded, fixed summation order.
Result<DescentResult> minimizeInjective(MatrixX3i const& F, MatrixX3d const& V,
                                        std::vector<int> const& boundary,
                                        ChartObjective const& energy, ChartHessian const& hessian,
                                        MatrixX2d& uv,
                                        DescentOptions const& options,
                                        ProgressCallback const& progress = {},
                                        std::string const& stage = "param",
                                        int iteration_offset = 0, double fraction = 0);

// Largest t > 0 such that every face keeps det(U + s·D) > 0 for all s in [0, t) when uv moves along
// direction (#V by 2); +infinity if no face ever degenerates.
double maxInjectiveStep(MatrixX3i const& F, MatrixX2d const& uv, MatrixX2d const& direction);

}  // namespace sigparam
