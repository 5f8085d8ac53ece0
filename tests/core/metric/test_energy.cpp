#include "sigparam/metric/energy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>

#include "core/metric/metric_test_util.h"
#include "sigparam/metric/affine_rule.h"

namespace sigparam {
namespace {

using testing_metric::PositionSignal;

std::vector<int> allFaces(Mesh const& m) {
  std::vector<int> f(m.numFaces());
  std::iota(f.begin(), f.end(), 0);
  return f;
}

// Sets mesh.UV = M (x, y) for the planar unit-square mesh.
void setLinearUv(Mesh& m, Eigen::Matrix2d const& M) {
  m.UV.resize(m.numVertices(), 2);
  for (int v = 0; v < m.numVertices(); ++v)
    m.UV.row(v) = (M * Eigen::Vector2d(m.V(v, 0), m.V(v, 1))).transpose();
}

Eigen::Matrix2d rotation(double theta) {
  Eigen::Matrix2d R;
  R << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  return R;
}

// welsum of a single channel 2x2 Hessian [[a, c], [c, b]] in texture axes:
// hss^2/5 + 2 hss htt/9 + 4 hst^2/9 + htt^2/5.
double welsum1(double hss, double hst, double htt) {
  return hss * hss / 5 + 2 * hss * htt / 9 + 4 * hst * hst / 9 + htt * htt / 5;
}

TEST(Energy, MetricNamesRoundTrip) {
  for (Metric m : {Metric::kLinear, Metric::kConstant, Metric::kStretch})
    EXPECT_EQ(parseMetric(metricName(m)), m);
  EXPECT_STREQ(metricName(Metric::kLinear), "linear");
  EXPECT_STREQ(metricName(Metric::kConstant), "constant");
  EXPECT_STREQ(metricName(Metric::kStretch), "stretch");
  EXPECT_FALSE(parseMetric("Linear").has_value());
  EXPECT_FALSE(parseMetric("").has_value());
}

TEST(Energy, WelsumAndQMatchTheTextureHessian) {
  // welsum(Q H Q^T) for H = h h^T equals welsum1 of J^T Hess J.
  Eigen::Matrix2d J;
  J << 0.7, -1.1, 0.4, 1.9;
  Eigen::Matrix2d Hs;
  Hs << 2.0, 0.3, 0.3, -0.8;
  Eigen::Vector3d const h(Hs(0, 0), Hs(0, 1), Hs(1, 1));
  Eigen::Matrix2d const Ht = J.transpose() * Hs * J;
  EXPECT_NEAR(welsum(transformHtilde(h * h.transpose(), J)), welsum1(Ht(0, 0), Ht(0, 1), Ht(1, 1)),
              1e-12);
  // The form of docs/ARCHITECTURE.md "The metric": tr^2/9 + 2|M|_F^2/9 - 2(m_ss^2 + m_tt^2)/15.
  double const tr = Ht.trace(), fro = Ht.squaredNorm();
  EXPECT_NEAR(welsum1(Ht(0, 0), Ht(0, 1), Ht(1, 1)),
              tr * tr / 9 + 2 * fro / 9 - 2 * (Ht(0, 0) * Ht(0, 0) + Ht(1, 1) * Ht(1, 1)) / 15,
              1e-12);
}

TEST(Energy, WelsumWeightsAreTheLinearFormOfWelsum) {
  // welsum(M) = tr(W·M) for symmetric M, the form the optimizer differentiates (param/chart_energy).
  Eigen::Matrix3d A;
  A << 0.3, -1.2, 2.0, 0.7, 0.1, -0.4, 1.5, 0.9, -2.2;
  Eigen::Matrix3d const M = A * A.transpose();
  EXPECT_NEAR((welsumWeights() * M).trace(), welsum(M), 1e-12 * M.norm());
  EXPECT_TRUE(welsumWeights().isApprox(welsumWeights().transpose()));
}

// Closed form: unit square, identity UV, g = A x^2 + B y^2 (one channel). H = [2A, 0, 2B]^T[...],
// welsum = 4A^2/5 + 2(2A)(2B)/9 + 4B^2/5 = 4A^2/5 + 8AB/9 + 4B^2/5, R = welsum/4 integrated over
// area 1, UV area 1: E_linear = A^2/5 + 2AB/9 + B^2/5.
TEST(Energy, LinearEnergyClosedFormOnUnitSquare) {
  Mesh m = testing_metric::unitSquare(16);
  for (auto [A, B] : {std::pair{1.0, 0.25}, {0.3, -0.6}, {2.0, 2.0}}) {
    PositionSignal const sig(m, 1, [A = A, B = B](Eigen::Vector3d const& p, double* o) {
      o[0] = A * p.x() * p.x() + B * p.y() * p.y();
    });
    Result<FaceTensors> t = computeFaceTensors(m, sig);
    ASSERT_TRUE(t.isOk());
    ChartEnergy const e = chartEnergy(Metric::kLinear, t.value(), m, allFaces(m));
    double const expected = A * A / 5 + 2 * A * B / 9 + B * B / 5;
    EXPECT_NEAR(e.uv_area, 1.0, 1e-12);
    EXPECT_NEAR(e.energy, expected, 0.01 * std::abs(expected)) << A << " " << B;
    EXPECT_NEAR(e.energy, expected, 1e-8 * std::abs(expected)) << "fit of a quadratic is exact";
    // Constant metric: ∫ |∇g|^2 = ∫ 4A^2 x^2 + 4B^2 y^2 = 4(A^2 + B^2)/3 (exact up to the
    // piecewise-linear gradient: within 1% at 16 cells).
    ChartEnergy const c = chartEnergy(Metric::kConstant, t.value(), m, allFaces(m));
    EXPECT_NEAR(c.energy, 4 * (A * A + B * B) / 3, 0.01 * 4 * (A * A + B * B) / 3);
    // Stretch: isometric map, tr(J^T J) = 2 per unit area.
    EXPECT_NEAR(chartEnergy(Metric::kStretch, t.value(), m, allFaces(m)).energy, 2.0, 1e-12);
  }
}

// Paper §4.2. UV map (s, t) = M (x, y), M = R(theta) diag(w, 1/w) (unit UV area). The map from
// texture to surface is M^-1, so the texture-space Hessian is M^-T diag(2A, 2B) M^-1
// = R diag(2A/w^2, 2B w^2) R^T. At theta = 0, welsum = 4A^2/(5w^4) + 4B^2 w^4/5 + 8AB/9, minimized
// at w^4 = A/B: w* = |A/B|^(1/4). The surface sample spacing is then 1/w* = |B/A|^(1/4) along x and
// w* = |A/B|^(1/4) along y, ratio |A/B|^(1/2) = Nadler's optimal aspect ratio (more samples along
// the direction of larger curvature). (The paper's w is the width of the rectangle the square is
// mapped to in its own convention; its aspect statement is the same ratio.) For theta != 0 the
// rotated Hessian diag(a, b) has m_ss^2 + m_tt^2 smaller than a^2 + b^2 unless a = b, so by
// welsum = tr^2/9 + 2|M|_F^2/9 - 2(m_ss^2 + m_tt^2)/15 the energy is smallest at theta = 0 mod pi/2
// and largest at 45°, where it is 7(a+b)^2/45 + (a-b)^2/9 against a^2/5 + 2ab/9 + b^2/5 at 0°: for
// b -> 0 that is 4/15 against 1/5, a third more. At w = w* the texture Hessian is isotropic
// (a = b = 2 sqrt(AB)) and the energy does not depend on theta.
double analyticEnergy(double A, double B, double w, double theta) {
  Eigen::Matrix2d const Ht = rotation(theta) *
                             Eigen::Vector2d(2 * A / (w * w), 2 * B * w * w).asDiagonal() *
                             rotation(theta).transpose();
  return welsum1(Ht(0, 0), Ht(0, 1), Ht(1, 1)) / 4;  // area 1, UV area 1
}

TEST(Energy, LinearEnergyOptimumMatchesNadler) {
  Mesh m = testing_metric::unitSquare(64);
  for (auto [A, B] : {std::pair{1.0, 0.25}, {1.0, 1.0 / 16}, {0.3, 0.6}}) {
    PositionSignal const sig(m, 1, [A = A, B = B](Eigen::Vector3d const& p, double* o) {
      o[0] = A * p.x() * p.x() + B * p.y() * p.y();
    });
    Result<FaceTensors> tr = computeFaceTensors(m, sig);
    ASSERT_TRUE(tr.isOk());
    FaceTensors const& t = tr.value();
    std::vector<int> const faces = allFaces(m);
    auto energy = [&](double w, double theta) {
      setLinearUv(m, rotation(theta) * Eigen::Vector2d(w, 1 / w).asDiagonal());
      return chartEnergy(Metric::kLinear, t, m, faces).energy;
    };
    double const wstar = std::pow(std::abs(A / B), 0.25);
    // Scan w (log steps of 0.2% over [0.76, 1.68] w*) and theta (3° steps over [0, 180°), hitting 0, 45, 90, 135).
    double best = INFINITY, best_w = 0;
    for (int i = -200; i <= 200; ++i) {
      double const w = wstar * std::exp(0.002 * i) * 1.13;  // grid not centred on the answer
      double const e = energy(w, 0.0);
      if (e < best) best = e, best_w = w;
    }
    EXPECT_NEAR(best_w, wstar, 0.01 * wstar) << A << " " << B;
    EXPECT_NEAR(best, analyticEnergy(A, B, wstar, 0), 1e-6 * best);
    // Off the optimal w, theta = 0 mod 90° is best and 45° worst, with the analytic values.
    for (double w : {1.0, wstar * 1.5}) {
      double best_e = INFINITY, best_t = 0, worst_e = 0, worst_t = 0;
      for (int deg = 0; deg < 180; deg += 3) {
        double const e = energy(w, deg * M_PI / 180);
        EXPECT_NEAR(e, analyticEnergy(A, B, w, deg * M_PI / 180), 1e-6 * e);
        if (e < best_e) best_e = e, best_t = deg;
        if (e > worst_e) worst_e = e, worst_t = deg;
      }
      EXPECT_TRUE(best_t == 0 || best_t == 90) << "w " << w << " best at " << best_t;
      EXPECT_TRUE(worst_t == 45 || worst_t == 135) << "w " << w << " worst at " << worst_t;
      double const a = 2 * A / (w * w), b = 2 * B * w * w;
      double const ratio = (7 * (a + b) * (a + b) / 45 + (a - b) * (a - b) / 9) /
                           (a * a / 5 + 2 * a * b / 9 + b * b / 5);
      EXPECT_NEAR(worst_e / best_e, ratio, 1e-6 * ratio);
      EXPECT_GT(ratio, 1.0);
      EXPECT_LE(ratio, 4.0 / 3.0 + 1e-12);  // "up to a third more"
    }
    // Joint scan: the minimum over (w, theta) is at w*, where theta does not matter.
    double jbest = INFINITY, jw = 0;
    for (int i = -30; i <= 30; ++i)
      for (int deg = 0; deg < 90; deg += 15) {
        // 1% steps in w
        double const w = wstar * std::exp(0.01 * i) * 1.004;
        double const e = energy(w, deg * M_PI / 180);
        if (e < jbest) jbest = e, jw = w;
      }
    EXPECT_NEAR(jw, wstar, 0.01 * wstar);
    EXPECT_NEAR(energy(wstar, 0.0), energy(wstar, M_PI / 4), 1e-6 * jbest);
  }
  // Strong anisotropy (b -> 0): 45° costs a third more.
  double const a = 1.0, b = 1e-6;
  double const r = (7 * (a + b) * (a + b) / 45 + (a - b) * (a - b) / 9) / (a * a / 5 + 2 * a * b / 9 + b * b / 5);
  EXPECT_NEAR(r, 4.0 / 3.0, 1e-5);
}

// A curved surface with a non-polynomial signal and a non-trivial UV map (its planar projection
// distorted).
struct CurvedCase {
  Mesh m;
  FaceTensors t;
};
CurvedCase curvedCase() {
  CurvedCase c;
  c.m = testing_metric::unitSquare(12);
  for (int v = 0; v < c.m.numVertices(); ++v) {
    double const x = c.m.V(v, 0), y = c.m.V(v, 1);
    c.m.V(v, 2) = 0.2 * std::sin(3 * x + y);
    c.m.UV.row(v) << x + 0.1 * y * y, 0.8 * y + 0.05 * std::sin(4 * x);
  }
  PositionSignal const sig(c.m, 2, [](Eigen::Vector3d const& p, double* o) {
    o[0] = std::sin(4 * p.x()) * std::exp(p.y());
    o[1] = p.z() * p.z() + std::cos(3 * p.y());
  });
  Result<FaceTensors> t = computeFaceTensors(c.m, sig);
  c.t = std::move(t.value());
  return c;
}

void transformUv(Mesh& m, Eigen::Matrix2d const& M) {
  for (int v = 0; v < m.numVertices(); ++v) m.UV.row(v) = (M * m.UV.row(v).transpose()).transpose();
}

TEST(Energy, InvariantToUniformUvScale) {
  CurvedCase c = curvedCase();
  std::vector<int> const faces = allFaces(c.m);
  for (Metric metric : {Metric::kLinear, Metric::kConstant, Metric::kStretch}) {
    Mesh m = c.m;
    double const e0 = chartEnergy(metric, c.t, m, faces).energy;
    double const s0 = chartEnergy(metric, c.t, m, faces).face_sum;
    transformUv(m, Eigen::Matrix2d::Identity() * 3.7);
    ChartEnergy const e1 = chartEnergy(metric, c.t, m, faces);
    EXPECT_NEAR(e1.energy, e0, 1e-12 * e0) << metricName(metric);
    // The face sum itself is not invariant: K/a^2 (linear) or K/a (others).
    double const q = metric == Metric::kLinear ? 2 : 1;
    EXPECT_NEAR(e1.face_sum, s0 / std::pow(3.7 * 3.7, q), 1e-12 * s0) << metricName(metric);
    EXPECT_EQ(scaleInvariantEnergy(metric, c.t, m, faces), e1.energy);
  }
  EXPECT_DOUBLE_EQ(allocationExponent(Metric::kLinear), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(allocationExponent(Metric::kConstant), 0.5);
}

TEST(Energy, LinearInvariantTo90DegreesAndReflectionsNotTo45) {
  CurvedCase c = curvedCase();
  std::vector<int> const faces = allFaces(c.m);
  double const e0 = chartEnergy(Metric::kLinear, c.t, c.m, faces).energy;
  Eigen::Matrix2d refl;
  refl << 1, 0, 0, -1;
  for (Eigen::Matrix2d const& M : {rotation(M_PI / 2), rotation(M_PI), Eigen::Matrix2d(refl),
                                   Eigen::Matrix2d(rotation(M_PI / 2) * refl)}) {
    Mesh m = c.m;
    transformUv(m, M);
    EXPECT_NEAR(chartEnergy(Metric::kLinear, c.t, m, faces).energy, e0, 1e-12 * e0);
  }
  Mesh m = c.m;
  transformUv(m, rotation(M_PI / 4));
  double const e45 = chartEnergy(Metric::kLinear, c.t, m, faces).energy;
  EXPECT_GT(std::abs(e45 - e0), 1e-3 * e0);
  // Constant and stretch metrics are rotation invariant.
  for (Metric metric : {Metric::kConstant, Metric::kStretch}) {
    double const a = chartEnergy(metric, c.t, c.m, faces).energy;
    EXPECT_NEAR(chartEnergy(metric, c.t, m, faces).energy, a, 1e-12 * a) << metricName(metric);
  }
}

TEST(Energy, DegenerateUvTriangleGivesInfiniteEnergy) {
  CurvedCase c = curvedCase();
  Mesh m = c.m;
  m.UV.row(m.F(0, 1)) = m.UV.row(m.F(0, 0));
  m.UV.row(m.F(0, 2)) = m.UV.row(m.F(0, 0));
  EXPECT_TRUE(std::isinf(chartEnergy(Metric::kLinear, c.t, m, allFaces(m)).energy));
}

TEST(Energy, PredictedSaeFollowsTheDocumentedFormula) {
  // Unit square with identity UV in [0,1]^2 over a W x H texture, g = A x^2 + B y^2: in texel
  // coordinates (u W, v H), J = diag(1/W, 1/H), h' = [2A/W^2, 0, 2B/H^2], so
  // Σ R_f = (4A^2/(5W^4) + 8AB/(9W^2H^2) + 4B^2/(5H^4)) / 4 and RMS = δ^2 sqrt(Σ R_f / 1), δ = 1/2.
  Mesh m = testing_metric::unitSquare(8);
  double const A = 1.5, B = -0.5;
  PositionSignal const sig(m, 1, [&](Eigen::Vector3d const& p, double* o) {
    o[0] = A * p.x() * p.x() + B * p.y() * p.y();
  });
  Result<FaceTensors> t = computeFaceTensors(m, sig);
  ASSERT_TRUE(t.isOk());
  int const W = 64, H = 32;
  SaePrediction const p = predictedSae(t.value(), m, allFaces(m), W, H);
  double const W4 = std::pow(W, 4), H4 = std::pow(H, 4), W2H2 = std::pow(W * H, 2);
  double const sum_r = (4 * A * A / (5 * W4) + 8 * A * B / (9 * W2H2) + 4 * B * B / (5 * H4)) / 4;
  EXPECT_NEAR(p.sum_r, sum_r, 1e-8 * sum_r);
  EXPECT_NEAR(p.area, 1.0, 1e-12);
  EXPECT_NEAR(p.integrated_squared_error, sum_r / 16, 1e-8 * sum_r);
  EXPECT_NEAR(p.rms, 0.25 * std::sqrt(sum_r), 1e-8 * p.rms);
  // Doubling the texture size divides the predicted RMS by 4 (second order).
  SaePrediction const p2 = predictedSae(t.value(), m, allFaces(m), 2 * W, 2 * H);
  EXPECT_NEAR(p.rms / p2.rms, 4.0, 1e-9);
}

// A kink of slope jump Δ = 2s along the line x = 1/2 of the unit square (identity UV over a W x H
// texture): in texel coordinates the jump is 2s/W per texel, the line is H texels long and
// ρ = area / texel area = 1/(WH), so K = (1/90) · ρ · (2s/W)² · H = 4s²/(90 W³), independent of H. Every
// other interior edge (the signal is linear on each side) adds nothing; a UV seam along the kink
// removes it (chart borders are not kinks).
TEST(Energy, KinkEnergyOfAStraightKinkMatchesTheFormula) {
  Mesh m = testing_metric::unitSquare(8);
  double const s = 0.7;
  PositionSignal const sig(m, 1, [&](Eigen::Vector3d const& p, double* o) {
    o[0] = s * std::abs(p.x() - 0.5) + 0.3 * p.y() - 0.1 * p.x();
  });
  Result<FaceTensors> t = computeFaceTensors(m, sig);
  ASSERT_TRUE(t.isOk());
  for (auto [W, H] : {std::pair{64, 32}, std::pair{128, 64}, std::pair{64, 64}}) {
    KinkEnergy const k = kinkEnergy(t.value(), m, allFaces(m), W, H);
    double const expected = 4 * s * s / (90.0 * W * W * W);
    EXPECT_NEAR(k.sum, expected, 1e-9 * expected) << W << "x" << H;
    EXPECT_EQ(k.edges, 176);  // (3·128 − 32)/2 interior edges (32 of the 208 are on the boundary)
  }
  // predictedSae adds it to the Taylor term, which is 0 here.
  SaePrediction const p = predictedSae(t.value(), m, allFaces(m), 64, 64);
  EXPECT_NEAR(p.kink, 4 * s * s / (90.0 * 64 * 64 * 64), 1e-12);
  EXPECT_NEAR(p.rms_with_kinks, std::sqrt((p.integrated_squared_error + p.kink) / p.area), 1e-15);
  // Only the faces listed count: without the right half, no edge on the kink is interior.
  std::vector<int> left;
  for (int f = 0; f < m.numFaces(); ++f)
    if (m.V(m.F(f, 0), 0) + m.V(m.F(f, 1), 0) + m.V(m.F(f, 2), 0) < 1.5) left.push_back(f);
  EXPECT_LT(kinkEnergy(t.value(), m, left, 64, 64).sum, 1e-20);
  // A UV seam along x = 1/2: the right half's faces get their own copies of their vertices, the
  // whole half translated in UV (so no Jacobian changes).
  Mesh cut = m;
  int const nv = m.numVertices();
  cut.V.conservativeResize(2 * nv, 3);
  cut.UV.conservativeResize(2 * nv, 2);
  for (int v = 0; v < nv; ++v) {
    cut.V.row(nv + v) = m.V.row(v);
    cut.UV.row(nv + v) = m.UV.row(v) + Eigen::RowVector2d(0.01, 0);
  }
  for (int f = 0; f < cut.numFaces(); ++f) {
    if (m.V(m.F(f, 0), 0) + m.V(m.F(f, 1), 0) + m.V(m.F(f, 2), 0) < 1.5) continue;
    for (int c = 0; c < 3; ++c) cut.F(f, c) += nv;
  }
  EXPECT_LT(kinkEnergy(t.value(), cut, allFaces(cut), 64, 64).sum, 1e-20);

  // The same kink as a chart border (the cut): predictedSae's border term. The left faces' outward
  // derivative across x = 1/2 is −s − 0.1, the right side's continuation s − 0.1, so Δ = 2s; the
  // surface distance per texel across the line is 1/W and ρ = 1/(WH): each side adds
  // ρ · H · (1/W)² · Δ² = 4s²/W³, and the square's outer boundary (no other side) nothing.
  for (int W : {64, 128}) {
    SaePrediction const whole = predictedSae(t.value(), m, allFaces(m), W, W / 2);
    EXPECT_LT(whole.border, 1e-20) << W;  // no chart border but the mesh's boundary
    SaePrediction const b = predictedSae(t.value(), cut, allFaces(cut), W, W / 2);
    double const expected = 8 * s * s / (double(W) * W * W);
    EXPECT_NEAR(b.border, expected, 1e-9 * expected) << W;
    EXPECT_LT(b.kink, 1e-20);
    EXPECT_LT(b.hot, 1e-20);  // linear on every face
  }
}

// A signal that turns inside the faces (sin 9x on a 2 × 2 grid: several periods per face) is a hot
// spot on every face: hot is each face's gradient variance in texel units, which scales with h²
// (a texture twice as large divides it by 4); a linear signal has none.
TEST(Energy, HotSpotsAreFacesWhoseGradientTurns) {
  Mesh m = testing_metric::unitSquare(2);
  PositionSignal const wavy(m, 1, [&](Eigen::Vector3d const& p, double* o) { o[0] = std::sin(9 * 2 * M_PI * p.x()); });
  Result<FaceTensors> t = computeFaceTensors(m, wavy);
  ASSERT_TRUE(t.isOk());
  SaePrediction const p = predictedSae(t.value(), m, allFaces(m), 64, 64);
  SaePrediction const p2 = predictedSae(t.value(), m, allFaces(m), 128, 128);
  EXPECT_GT(p.hot, 0);
  EXPECT_NEAR(p.hot / p2.hot, 4.0, 1e-9);
  // At most the whole ∫|∇g|² in texel units (J = I/64 here: tr IMT / 64²).
  double imt = 0;
  for (int f = 0; f < m.numFaces(); ++f) imt += t->imt[f].trace();
  EXPECT_LE(p.hot, imt / (64.0 * 64.0) * (1 + 1e-12));
  PositionSignal const linear(m, 1, [&](Eigen::Vector3d const& q, double* o) { o[0] = 0.4 * q.x() - q.y(); });
  Result<FaceTensors> tl = computeFaceTensors(m, linear);
  ASSERT_TRUE(tl.isOk());
  EXPECT_LT(predictedSae(tl.value(), m, allFaces(m), 64, 64).hot, 1e-20);
  // A gradient that varies, but by less than twice its mean on every face ((x + 2)², slope 4..6 on
  // an 8 × 8 grid), is no hot spot.
  Mesh fine = testing_metric::unitSquare(8);
  PositionSignal const curved(fine, 1, [&](Eigen::Vector3d const& q, double* o) { o[0] = (q.x() + 2) * (q.x() + 2); });
  Result<FaceTensors> tc = computeFaceTensors(fine, curved);
  ASSERT_TRUE(tc.isOk());
  SaePrediction const pc = predictedSae(tc.value(), fine, allFaces(fine), 64, 64);
  EXPECT_EQ(pc.hot, 0.0);
  EXPECT_GT(pc.sum_r, 0.0);
}

// modelledSae is the documented sum of the terms with saeModel's coefficients, plus the scaled
// rounding noise; nothing but the noise for an exactly reproduced signal; 0 without area.
TEST(Energy, ModelledSaeIsTheFittedSumOfTheTerms) {
  SaePrediction p;
  p.area = 2.0;
  p.integrated_squared_error = 1e-6;
  p.kink = 2e-6;
  p.hot = 3e-6;
  p.border = 4e-6;
  for (bool lsq : {false, true}) {
    SaeModel const c = saeModel(lsq);
    double const e = c.taylor * 1e-6 + c.kink * 2e-6 + c.hot * 3e-6 + c.border * 4e-6;
    EXPECT_NEAR(modelledSae(p, lsq, 5e-6), std::sqrt(e / 2.0 + c.quantization * 5e-6), 1e-15);
    SaePrediction exact;
    exact.area = 1.0;
    EXPECT_NEAR(modelledSae(exact, lsq, 5e-6), std::sqrt(c.quantization * 5e-6), 1e-15);
    EXPECT_EQ(modelledSae(SaePrediction{}, lsq, 5e-6), 0.0);
    // An infinite term (a degenerate UV triangle) makes the prediction infinite where it is weighed,
    // and counts for nothing where it is not.
    SaePrediction degenerate = p;
    degenerate.integrated_squared_error = std::numeric_limits<double>::infinity();
    double const d = modelledSae(degenerate, lsq, 5e-6);
    if (c.taylor != 0) {
      EXPECT_TRUE(std::isinf(d)) << lsq;
    } else {
      EXPECT_NEAR(d, std::sqrt((e - c.taylor * 1e-6) / 2.0 + c.quantization * 5e-6), 1e-15) << lsq;
    }
  }
}

}  // namespace
}  // namespace sigparam
