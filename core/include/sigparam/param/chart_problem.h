// The input of chart parameterization: one chart (a topological disk) with per-face tensors.
// Filled by the pipeline from the metric stage's output (sigparam/metric/); param/ does not depend on it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/util/status.h"

namespace sigparam {

// Which energy the chart optimizer minimizes (all three are invariant to a uniform scale of the UVs).
enum class ParamMetric {
  kStretch,   // Sander et al. 2001 L2 geometric stretch: (Σ A_f·tr(JᵀJ)) · Σ areaUV
  kConstant,  // Sander et al. 2002 piecewise-constant signal IMT: (Σ tr(Jᵀ·IMT_f·J)) · Σ areaUV
  kLinear,    // the paper's piecewise-linear metric (§4): (Σ ¼·welsum(Q·H̃_f·Qᵀ)) · (Σ areaUV)²
};

char const* paramMetricName(ParamMetric metric);

// One chart. With U = [u1−u0 | u2−u0] (texture edge matrix of a face) J = X·U⁻¹ maps texture to canonical
// coordinates. Preconditions checked by validateChartProblem (Status, not asserts: the data is derived
// from user meshes).
struct ChartProblem {
  MatrixX3i F;                          // #F by 3 chart-local vertex indices 0..#V-1; a topological disk
  MatrixX3d V;                          // #V by 3 3-D positions (used for the initial embedding's weights)
  std::vector<Eigen::Matrix2d> X;       // #F: canonical edge matrix [x1−x0 | x2−x0], det X > 0 (any
                                        // orientation-preserving isometric 2-D frame of the face)
  std::vector<double> area;             // #F: 3-D area (= det X / 2)
  std::vector<Eigen::Matrix3d> htilde;  // #F: H̃ in the frame of X (paper §4.1); needed for kLinear
  std::vector<Eigen::Matrix2d> imt;     // #F: signal IMT in the frame of X (Sander 2002); for kConstant
};

// Checks sizes, index ranges, finiteness, det X > 0, area > 0, every vertex used, and that the tensors
// needed by `metric` are present. Does not check the topology (see checkDiskTopology).
Status validateChartProblem(ChartProblem const& problem, ParamMetric metric);

// Builds X and area from V and F with the canonical frame x0=(0,0), x1=(|p1−p0|,0), x2 in the upper half
// plane (docs/ARCHITECTURE.md "The metric"). Leaves htilde/imt empty. Convenience for tests and stretch.
ChartProblem makeChartProblem(MatrixX3i const& F, MatrixX3d const& V);

}  // namespace sigparam
