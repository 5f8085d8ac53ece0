// Chart energies of the three metrics and the predicted signal approximation error.
//  - kLinear: piecewise-linear signal approximation error of Tewari, Snyder, Sander, Gortler, Hoppe,
//    "Signal-Specialized Parameterization for Piecewise Linear Reconstruction" (SGP 2004) §4-§5:
//    E = (Σ_f R_f) · (Σ_f areaUV_f)^2, R_f = welsum(Q H~_f Q^T)/4.
//  - kConstant: piecewise-constant signal stretch of Sander, Gortler, Snyder, Hoppe,
//    "Signal-Specialized Parametrization" (EGWR 2002): E = (Σ_f tr(J^T IMT_f J)) · Σ_f areaUV_f.
//  - kStretch: L2 geometric stretch of Sander, Snyder, Gortler, Hoppe, "Texture Mapping Progressive
//    Meshes" (SIGGRAPH 2001): E = (Σ_f tr(J^T (A_f I) J)) · Σ_f areaUV_f.
// J = X_f U_f^-1 maps texture to canonical coordinates (metric/affine_rule.h). All three energies are
// invariant to a uniform scale of the UVs; kConstant and kStretch are invariant to any rotation or
// reflection of the UVs, kLinear only to multiples of 90° and reflections.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/metric/face_tensors.h"

namespace sigparam {

enum class Metric { kLinear, kConstant, kStretch };

// "linear", "constant", "stretch".
char const* metricName(Metric m);
// Inverse of metricName; std::nullopt for an unknown name.
std::optional<Metric> parseMetric(std::string_view name);

// Per-face terms, for a face whose texture edge matrix is U (metric/affine_rule.h). A degenerate
// texture triangle (det U == 0) gives +infinity unless the tensor is zero.
//  kLinear: R_f = welsum(Q H~ Q^T)/4; kConstant: tr(J^T IMT J); kStretch: A_f tr(J^T J).
double faceEnergyTerm(Metric m, FaceTensors const& t, int f, Eigen::Matrix2d const& U);

// Texture edge matrix U = [u1-u0 | u2-u0] of face f from mesh.UV (mesh.hasUV() required), with the
// UVs scaled per axis by (su, sv) (e.g. texture size W, H for texel units).
Eigen::Matrix2d faceUvEdges(Mesh const& mesh, int f, double su = 1.0, double sv = 1.0);

struct ChartEnergy {
  double face_sum = 0;  // Σ_f of the per-face term (Σ R_f, Σ tr(J^T IMT J) or Σ A_f tr(J^T J))
  double uv_area = 0;   // Σ_f |areaUV_f|
  double energy = 0;    // scale-invariant energy: face_sum * uv_area^2 (kLinear) or
                        // face_sum * uv_area (kConstant, kStretch)
};

// Energy of the chart made of `faces` (indices into mesh.F and t) with the mesh's UVs
// (mesh.hasUV() required, t computed on the same mesh). A chart with a degenerate UV triangle
// where the tensor is non-zero has energy +infinity.
ChartEnergy chartEnergy(Metric m, FaceTensors const& t, Mesh const& mesh,
                        std::vector<int> const& faces);

// The scale-invariant energy K_c used to allocate texture area between charts: scaling chart c to
// UV area a_c makes its face_sum K_c / a_c^2 (kLinear) or K_c / a_c (kConstant, kStretch). Same
// number as chartEnergy(...).energy.
double scaleInvariantEnergy(Metric m, FaceTensors const& t, Mesh const& mesh,
                            std::vector<int> const& faces);

// Exponent p of the optimal allocation a_c ∝ K_c^p minimizing Σ_c K_c / a_c^q subject to
// Σ_c a_c = const: p = 1/(q+1), i.e. 1/3 for kLinear, 1/2 for kConstant and kStretch (for kStretch
// K_c ≈ 2 A_c^2 for a near-isometric chart, so this is area-proportional allocation).
double allocationExponent(Metric m);

// Edge-kink term of bilinear reconstruction (not in the paper's Taylor model, which assumes a smooth
// signal): across an edge interior to a chart the signal's texture-space gradient jumps, because
// the truth lives on the piecewise-flat mesh and the piecewise-linear map changes its Jacobian
// there. Linear interpolation at spacing h of a function whose derivative normal to a line jumps by
// Δ has a squared error integrated across the line of Δ²·h³/90 on average over the line's offset
// from the grid (∫₀ʰ a²(h−a)²/(3h) da / h), per unit length. Per interior edge e between faces f
// and g, in texture coordinates scaled by (su, sv) (texel units: h = 1):
//   K_e = (1/90) · ρ_e · |(G_f − G_g)·p_e|² / |p_e|,
// G = edge_gradient · J (channels by 2, the one-sided gradient in texture coordinates),
// p_e = the edge vector rotated by 90° (so (G_f − G_g)·p_e/|p_e| is the jump Δ), and
// ρ_e = ½(A_f/areaUV_f + A_g/areaUV_g) converting texture area to surface area. Scaling the UVs by s
// scales K by s⁻³ (the Taylor term Σ R_f by s⁻⁴): the kinks dominate at high resolution.
// Interior edges: shared by two faces of `faces` with the same POSITION and TEXCOORD_0 on both ends
// (faceAdjacency with uv_seams). Needs t.edge_gradient; faces with a degenerate UV triangle are
// skipped.
struct KinkEnergy {
  double sum = 0;  // Σ_e K_e
  int edges = 0;   // interior edges counted
};
// per_face (optional): resized to #F, each K_e split evenly between its two faces. adjacency
// (optional): faceAdjacency(mesh, {}, true), for callers that evaluate many face sets or sizes.
struct FaceAdjacency;
KinkEnergy kinkEnergy(FaceTensors const& t, Mesh const& mesh, std::vector<int> const& faces,
                      double su = 1.0, double sv = 1.0, std::vector<double>* per_face = nullptr,
                      FaceAdjacency const* adjacency = nullptr);

// Predicted signal approximation error of an atlas (paper §4.1 prediction, docs/ARCHITECTURE.md "The metric"):
// UVs in [0,1]^2 over a W x H texture are measured in texel-proportional coordinates (u·W, v·H), in
// which the texel spacing is 2δ = 1, so δ = 1/2. The squared error integrated over the surface is
// about δ^4 Σ_f R_f (R_f in texel coordinates) and the RMS SAE over the surface about
// δ^2 sqrt(Σ_f R_f / Σ_f A_f). This holds asymptotically (smooth signal, dense sampling) and leaves
// out chart borders (gutter texels mixed in by bilinear filtering).
struct SaePrediction {
  double sum_r = 0;                     // Σ_f R_f in texel coordinates
  double area = 0;                      // Σ_f A_f (3-D)
  double integrated_squared_error = 0;  // δ^4 Σ_f R_f = Σ_f R_f / 16
  double rms = 0;                       // δ^2 sqrt(Σ_f R_f / Σ_f A_f)
  double kink = 0;                      // kinkEnergy in texel coordinates (integrated squared error)
  double rms_with_kinks = 0;            // sqrt((δ^4 Σ_f R_f + kink) / Σ_f A_f)
  // Two more terms for the fitted prediction (modelledSae), integrated squared errors like the
  // others (the RMS they give is first order in the texel size h for hot spots, h^1.5 for borders);
  // both 0 without edge gradients:
  double hot = 0;     // over the hot spots: faces whose gradient varies more than twice its mean
                      // (tr J^T IMT_f J − A_f·|ḡ_f J|² > 4·A_f·|ḡ_f J|², ḡ_f the mean of f's edge
                      // gradients), that variance in texel units: what no quadratic on f follows (∝ h²)
  double border = 0;  // over each chart border (an edge without a neighbour among `faces` across the
                      // same POSITION and TEXCOORD_0, with a neighbour across the same POSITION):
                      // ρ·|e|·|Δ·d|², Δ the jump between f's outward derivative across the edge and
                      // the neighbour's continuation, d the surface distance per texel across it,
                      // ρ·|e| the surface area of a strip one texel wide (∝ h³)
};
// adjacency (optional): faceAdjacency(mesh, {}, true); welded (optional): faceAdjacency(mesh), for
// the border term. Both depend on the mesh only: callers evaluating many face sets or sizes build
// them once.
SaePrediction predictedSae(FaceTensors const& t, Mesh const& mesh, std::vector<int> const& faces,
                           int width, int height, FaceAdjacency const* adjacency = nullptr,
                           FaceAdjacency const* welded = nullptr);

// The prediction a bake reports as sae.predicted and --target-sae sizes by: the integrated squared
// error as a sum of the terms above, with coefficients fitted on measured bakes of the four bundled
// models (scripts/fit_prediction.py, which also measures each model with the coefficients fitted on
// the other three; docs/RESULTS.md, "A prediction to trust"), plus the noise of rounding the texels
// (quantization_variance: Σ_c step_c²/12 per point of the stored values, scaled by the fitted share
// that survives bilinear filtering; fitted with the default rounding, "aware" for least-squares
// texels, so `nearest` and sRGB colour, whose encoded step is not a step of linear colour, are
// predicted less well):
//   rms = sqrt((a·δ⁴ΣR + b·kink + c·hot + d·border) / area + e·quantization_variance).
// least_squares: the coefficients of least-squares texels (BakeOptions::texels "lsq") instead of
// point samples. 0 for an empty prediction (no area); +infinity when a weighted term is (a
// degenerate UV triangle where the signal varies).
struct SaeModel {
  double taylor = 0, kink = 0, hot = 0, border = 0, quantization = 0;
};
SaeModel saeModel(bool least_squares);
double modelledSae(SaePrediction const& p, bool least_squares, double quantization_variance);

}  // namespace sigparam
