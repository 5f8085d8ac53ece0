// Chart energies of the linear (Tewari et al. 2004), constant (Sander et al. 2002) and stretch
// (Sander et al. 2001) metrics. See energy.h.
#include "sigparam/metric/energy.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

#include "sigparam/metric/affine_rule.h"
#include "sigparam/mesh/topology.h"

namespace sigparam {

char const* metricName(Metric m) {
  switch (m) {
    case Metric::kLinear: return "linear";
    case Metric::kConstant: return "constant";
    case Metric::kStretch: return "stretch";
  }
  return "unknown";
}

std::optional<Metric> parseMetric(std::string_view name) {
  if (name == "linear") return Metric::kLinear;
  if (name == "constant") return Metric::kConstant;
  if (name == "stretch") return Metric::kStretch;
  return std::nullopt;
}

double faceEnergyTerm(Metric m, FaceTensors const& t, int f, Eigen::Matrix2d const& U) {
  bool zero = false;
  switch (m) {
    case Metric::kLinear: zero = t.htilde[f].isZero(0.0); break;
    case Metric::kConstant: zero = t.imt[f].isZero(0.0); break;
    case Metric::kStretch: zero = t.area[f] == 0.0; break;
  }
  if (zero) return 0.0;
  if (U.determinant() == 0.0) return std::numeric_limits<double>::infinity();
  Eigen::Matrix2d const J = textureToCanonical(t.X[f], U);
  switch (m) {
    case Metric::kLinear: return faceLinearError(t.htilde[f], J);
    case Metric::kConstant: return transformImt(t.imt[f], J).trace();
    case Metric::kStretch: return t.area[f] * (J.transpose() * J).trace();
  }
  return 0.0;
}

Eigen::Matrix2d faceUvEdges(Mesh const& mesh, int f, double su, double sv) {
  assert(mesh.hasUV());
  Eigen::Vector2d const s(su, sv);
  Eigen::Vector2d const u0 = mesh.UV.row(mesh.F(f, 0)).transpose().cwiseProduct(s);
  Eigen::Vector2d const u1 = mesh.UV.row(mesh.F(f, 1)).transpose().cwiseProduct(s);
  Eigen::Vector2d const u2 = mesh.UV.row(mesh.F(f, 2)).transpose().cwiseProduct(s);
  return textureEdgeMatrix(u0, u1, u2);
}

ChartEnergy chartEnergy(Metric m, FaceTensors const& t, Mesh const& mesh,
                        std::vector<int> const& faces) {
  ChartEnergy e;
  for (int f : faces) {
    Eigen::Matrix2d const U = faceUvEdges(mesh, f);
    e.face_sum += faceEnergyTerm(m, t, f, U);
    e.uv_area += 0.5 * std::abs(U.determinant());
  }
  e.energy = m == Metric::kLinear ? e.face_sum * e.uv_area * e.uv_area : e.face_sum * e.uv_area;
  return e;
}

double scaleInvariantEnergy(Metric m, FaceTensors const& t, Mesh const& mesh,
                            std::vector<int> const& faces) {
  return chartEnergy(m, t, mesh, faces).energy;
}

double allocationExponent(Metric m) { return m == Metric::kLinear ? 1.0 / 3.0 : 0.5; }

KinkEnergy kinkEnergy(FaceTensors const& t, Mesh const& mesh, std::vector<int> const& faces,
                      double su, double sv, std::vector<double>* per_face,
                      FaceAdjacency const* adjacency) {
  KinkEnergy k;
  if (per_face) per_face->assign(mesh.numFaces(), 0.0);
  if (!t.hasEdgeGradients()) return k;
  FaceAdjacency own;
  if (!adjacency) own = faceAdjacency(mesh, {}, /*uv_seams=*/true);
  FaceAdjacency const& adj = adjacency ? *adjacency : own;
  std::vector<char> in(mesh.numFaces(), 0);
  for (int f : faces) in[f] = 1;
  Eigen::Vector2d const s(su, sv);
  auto uvOf = [&](int v) { return Eigen::Vector2d(mesh.UV.row(v).transpose().cwiseProduct(s)); };
  // One-sided texture-space gradient of face f at its edge opposite corner i, and ρ = A/areaUV.
  auto side = [&](int f, int i, Eigen::MatrixX2d* G, double* rho) {
    Eigen::Matrix2d const U = faceUvEdges(mesh, f, su, sv);
    double const d = U.determinant();
    if (!(std::abs(d) > 0) || !(t.area[f] > 0)) return false;
    *G = t.edgeGradient(f, i) * textureToCanonical(t.X[f], U);
    *rho = t.area[f] / (0.5 * std::abs(d));
    return true;
  };
  Eigen::MatrixX2d Gf, Gg;
  for (int f : faces) {
    for (int i = 0; i < 3; ++i) {
      int const g = adj.neighbour[f][i];
      if (g < f || !in[g]) continue;  // each interior edge once, from its lower face
      int const j = adj.neighbour_edge[f][i];
      double rf, rg;
      if (!side(f, i, &Gf, &rf) || !side(g, j, &Gg, &rg)) continue;
      Eigen::Vector2d const e = uvOf(mesh.F(f, (i + 2) % 3)) - uvOf(mesh.F(f, (i + 1) % 3));
      double const len = e.norm();
      if (!(len > 0)) continue;
      Eigen::Vector2d const p(-e.y(), e.x());
      double const jump2 = ((Gf - Gg) * p).squaredNorm();
      double const ke = (1.0 / 90.0) * 0.5 * (rf + rg) * jump2 / len;
      k.sum += ke;
      if (per_face) {
        (*per_face)[f] += 0.5 * ke;
        (*per_face)[g] += 0.5 * ke;
      }
      ++k.edges;
    }
  }
  return k;
}

namespace {
// SaePrediction::hot: the faces whose gradient variance exceeds this multiple of the squared mean
// gradient (the signal turns within the face, at a scale its quadratic fit does not follow).
constexpr double kHotSpotRatio = 4.0;

// In the canonical frame X of a face (corners 0, X.col(0), X.col(1)), its edge opposite corner i
// rotated by 90° to point out of the face, with the edge's length.
Eigen::Vector2d outward(Eigen::Matrix2d const& X, int i) {
  Eigen::Vector2d const c[3] = {Eigen::Vector2d::Zero(), X.col(0), X.col(1)};
  Eigen::Vector2d const e = c[(i + 2) % 3] - c[(i + 1) % 3];
  Eigen::Vector2d m(e.y(), -e.x());
  if (m.dot(c[i] - c[(i + 1) % 3]) > 0) m = -m;
  return m;
}
}  // namespace

SaePrediction predictedSae(FaceTensors const& t, Mesh const& mesh, std::vector<int> const& faces,
                           int width, int height, FaceAdjacency const* adjacency, FaceAdjacency const* welded) {
  SaePrediction p;
  FaceAdjacency own;
  if (!adjacency) own = faceAdjacency(mesh, {}, /*uv_seams=*/true);
  FaceAdjacency const& adj = adjacency ? *adjacency : own;
  std::vector<char> in(mesh.numFaces(), 0);
  for (int f : faces) in[f] = 1;
  bool const edges = t.hasEdgeGradients();
  FaceAdjacency own_welded;  // across chart borders too
  if (edges && !welded) own_welded = faceAdjacency(mesh);
  FaceAdjacency const& across = welded ? *welded : own_welded;
  for (int f : faces) {
    Eigen::Matrix2d const U = faceUvEdges(mesh, f, width, height);
    p.sum_r += faceEnergyTerm(Metric::kLinear, t, f, U);
    p.area += t.area[f];
    double const d = U.determinant();
    if (!edges || !(std::abs(d) > 0) || !(t.area[f] > 0)) continue;
    Eigen::Matrix2d const J = textureToCanonical(t.X[f], U);
    // A hot spot: the gradient's variance over f above 4 × its mean squared.
    double const gf = transformImt(t.imt[f], J).trace();  // ∫_f |∇g|² in texel units
    Eigen::MatrixX2d const mean = (t.edgeGradient(f, 0) + t.edgeGradient(f, 1) + t.edgeGradient(f, 2)) / 3.0;
    double const m2 = t.area[f] * (mean * J).squaredNorm();
    if (gf - m2 > kHotSpotRatio * m2) p.hot += gf - m2;
    // Border edges: the gutter beyond holds the signal shot from f's plane continued, which is
    // the neighbour's side: its value drifts from f's linear continuation by the jump Δ of the
    // derivative across the edge times the distance. Each border edge adds ρ·|e|·|Δ_texel|²
    // (a strip one texel wide, |e| texels long, of surface area ρ·|e|).
    double const rho = t.area[f] / (0.5 * std::abs(d));
    for (int i = 0; i < 3; ++i) {
      int const in_chart = adj.neighbour[f][i];
      if (in_chart >= 0 && in[in_chart]) continue;
      int const g = across.neighbour[f][i];
      if (g < 0 || !(t.area[g] > 0)) continue;  // a boundary of the mesh: no other side
      Eigen::Vector2d const nf = outward(t.X[f], i);
      double const e3 = nf.norm();
      if (!(e3 > 0)) continue;
      int const j = across.neighbour_edge[f][i];
      Eigen::VectorXd const jump = -t.edgeGradient(g, j) * outward(t.X[g], j) / e3 - t.edgeGradient(f, i) * nf / e3;
      // The edge opposite corner i in texels: u2 − u1, u0 − u2 or u1 − u0.
      double const len = (i == 0 ? Eigen::Vector2d(U.col(1) - U.col(0)) : Eigen::Vector2d(U.col(i == 1 ? 1 : 0))).norm();
      double const per_texel = rho * len / e3;  // surface distance across the edge per texel
      p.border += rho * len * per_texel * per_texel * jump.squaredNorm();
    }
  }
  double const delta = 0.5;  // texel spacing 2δ = 1 in texel coordinates
  double const d4 = delta * delta * delta * delta;
  p.integrated_squared_error = d4 * p.sum_r;
  p.rms = p.area > 0 ? delta * delta * std::sqrt(p.sum_r / p.area) : 0.0;
  p.kink = kinkEnergy(t, mesh, faces, width, height, nullptr, &adj).sum;
  p.rms_with_kinks = p.area > 0 ? std::sqrt((p.integrated_squared_error + p.kink) / p.area) : 0.0;
  return p;
}

SaeModel saeModel(bool least_squares) {
  // Fitted by scripts/fit_prediction.py (docs/RESULTS.md, "A prediction to trust").
  // Fitted on the four bundled models at 256-1024, object-space 16-bit and default (tangent-space,
  // 8-bit) bakes, both sample sets; the Taylor term's share is negligible at these sizes.
  if (least_squares) return {0.03474, 1.741, 0.08199, 0.03145, 0.3184};
  return {0.0, 3.802, 0.1026, 0.03866, 0.5774};
}

double modelledSae(SaePrediction const& p, bool least_squares, double quantization_variance) {
  if (!(p.area > 0)) return 0.0;
  SaeModel const m = saeModel(least_squares);
  double e = 0;
  // A term without weight does not count, even when it is infinite (a degenerate UV triangle).
  for (auto [c, term] : {std::pair{m.taylor, p.integrated_squared_error}, std::pair{m.kink, p.kink},
                         std::pair{m.hot, p.hot}, std::pair{m.border, p.border}}) {
    if (c != 0) e += c * term;
  }
  if (!std::isfinite(e)) return std::numeric_limits<double>::infinity();
  return std::sqrt(std::max(0.0, e) / p.area + m.quantization * quantization_variance);
}

}  // namespace sigparam
