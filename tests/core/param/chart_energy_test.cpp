// Analytic gradients of the chart energies against central finite differences, and the energies
// recomputed independently from their definitions (docs/ARCHITECTURE.md "The metric").
#include "sigparam/param/chart_energy.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "core/param/param_test_support.h"
#include "sigparam/param/embedding.h"

namespace sigparam {
namespace {

using param_test::loadChartProblem;

// A valid but far-from-optimal UV configuration: the Tutte embedding with each vertex moved randomly
// by a fraction of its smallest incident edge (still an embedding, checked).
MatrixX2d randomValidUv(ChartProblem const& p, unsigned seed) {
  MatrixX2d uv = tutteEmbedding(p.F, p.V).value();
  std::vector<double> shortest(uv.rows(), 1e300);
  for (int f = 0; f < p.F.rows(); ++f)
    for (int i = 0; i < 3; ++i) {
      int const a = p.F(f, i), b = p.F(f, (i + 1) % 3);
      double const l = (uv.row(a) - uv.row(b)).norm();
      shortest[a] = std::min(shortest[a], l);
      shortest[b] = std::min(shortest[b], l);
    }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int v = 0; v < uv.rows(); ++v) {
    uv(v, 0) += 0.2 * shortest[v] * u(rng);
    uv(v, 1) += 0.2 * shortest[v] * u(rng);
  }
  // Anisotropic global affine map so that J is far from a similarity.
  Eigen::Matrix2d M;
  M << 1.7, 0.4, -0.2, 0.6;
  uv = (uv * M.transpose()).eval();
  return uv;
}

// Small chart (a few hundred faces) so that the full finite-difference gradient is cheap.
ChartProblem smallProblem() { return loadChartProblem("nefertiti-low.glb"); }

void checkGradient(ChartProblem const& p, ParamMetric metric, EnergyOptions const& eo, unsigned seed) {
  MatrixX2d const uv = randomValidUv(p, seed);
  auto loop = checkDiskTopology(p.F, static_cast<int>(p.V.rows()));
  ASSERT_TRUE(loop.isOk());
  ASSERT_TRUE(checkEmbedding(p.F, uv, *loop).valid);
  MatrixX2d g;
  double const E = chartEnergy(p, uv, metric, eo, &g);
  ASSERT_TRUE(std::isfinite(E));
  ASSERT_GT(E, 0);
  double const extent = (uv.colwise().maxCoeff() - uv.colwise().minCoeff()).maxCoeff();
  double const h = 1e-6 * extent;
  double max_err = 0, max_g = 0;
  for (int v = 0; v < uv.rows(); ++v)
    for (int c = 0; c < 2; ++c) {
      MatrixX2d a = uv, b = uv;
      a(v, c) += h;
      b(v, c) -= h;
      double const fd = (chartEnergy(p, a, metric, eo) - chartEnergy(p, b, metric, eo)) / (2 * h);
      max_err = std::max(max_err, std::abs(fd - g(v, c)));
      max_g = std::max(max_g, std::abs(g(v, c)));
    }
  // Relative to the largest gradient entry (entries near 0 make per-entry relative errors meaningless).
  EXPECT_LT(max_err / max_g, 1e-5) << paramMetricName(metric) << " lambda=" << eo.stretch_fraction;
}

TEST(ChartEnergy, StretchGradientMatchesFiniteDifferences) {
  ChartProblem const p = smallProblem();
  checkGradient(p, ParamMetric::kStretch, EnergyOptions{}, 1);
}

TEST(ChartEnergy, ConstantGradientMatchesFiniteDifferences) {
  ChartProblem const p = smallProblem();
  checkGradient(p, ParamMetric::kConstant, EnergyOptions{}, 2);
}

TEST(ChartEnergy, LinearGradientMatchesFiniteDifferences) {
  ChartProblem const p = smallProblem();
  checkGradient(p, ParamMetric::kLinear, EnergyOptions{}, 3);
}

TEST(ChartEnergy, GradientsWithStretchFractionMatchFiniteDifferences) {
  ChartProblem const p = smallProblem();
  EnergyOptions eo;
  eo.stretch_fraction = 0.3;
  eo.signal_reference = 2.5;
  eo.stretch_reference = 7.0;
  checkGradient(p, ParamMetric::kConstant, eo, 4);
  checkGradient(p, ParamMetric::kLinear, eo, 5);
}

// E_lin recomputed from the closed form of docs/ARCHITECTURE.md "Optimization": H̃ = Σ λ_i v_i v_iᵀ, each v_i read
// as a symmetric 2×2 V_i, R_f = ¼·Σ λ_i welsum(Jᵀ·V_i·J) with the per-channel welsum
// m00²/5 + 2·m00·m11/9 + 4·m01²/9 + m11²/5 — independent of the Q-matrix code path.
TEST(ChartEnergy, LinearEnergyEqualsEigenDecompositionClosedForm) {
  ChartProblem const p = smallProblem();
  MatrixX2d const uv = randomValidUv(p, 7);
  double R = 0, A = 0;
  for (int f = 0; f < p.F.rows(); ++f) {
    Eigen::Matrix2d U;
    U.col(0) = (uv.row(p.F(f, 1)) - uv.row(p.F(f, 0))).transpose();
    U.col(1) = (uv.row(p.F(f, 2)) - uv.row(p.F(f, 0))).transpose();
    A += 0.5 * U.determinant();
    Eigen::Matrix2d const J = p.X[f] * U.inverse();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(p.htilde[f]);
    for (int i = 0; i < 3; ++i) {
      Eigen::Vector3d const v = es.eigenvectors().col(i);
      Eigen::Matrix2d Vi;
      Vi << v[0], v[1], v[1], v[2];
      Eigen::Matrix2d const M = J.transpose() * Vi * J;
      double const w = M(0, 0) * M(0, 0) / 5 + 2 * M(0, 0) * M(1, 1) / 9 + 4 * M(0, 1) * M(0, 1) / 9 +
                       M(1, 1) * M(1, 1) / 5;
      R += 0.25 * es.eigenvalues()[i] * w;
    }
  }
  double const expected = R * A * A;
  EXPECT_NEAR(chartMetricEnergy(p, uv, ParamMetric::kLinear), expected, 1e-9 * expected);
}

TEST(ChartEnergy, EnergiesAreScaleAndTranslationInvariant) {
  ChartProblem const p = smallProblem();
  MatrixX2d const uv = randomValidUv(p, 8);
  MatrixX2d moved = 3.7 * uv;
  moved.rowwise() += Eigen::RowVector2d(5, -2);
  for (ParamMetric m : {ParamMetric::kStretch, ParamMetric::kConstant, ParamMetric::kLinear}) {
    double const a = chartMetricEnergy(p, uv, m), b = chartMetricEnergy(p, moved, m);
    EXPECT_NEAR(a, b, 1e-9 * a) << paramMetricName(m);
  }
}

TEST(ChartEnergy, StretchOfAnIsometryIsTwiceAreaSquared) {
  // A planar chart mapped by its own xy coordinates: J is a rotation on every face, tr(JᵀJ) = 2.
  MatrixX3d V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  MatrixX3i F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  ChartProblem const p = makeChartProblem(F, V);
  MatrixX2d uv = V.leftCols(2);
  EXPECT_NEAR(chartMetricEnergy(p, uv, ParamMetric::kStretch), 2.0, 1e-12);
  // And rotation invariant; an inverted face gives +inf.
  Eigen::Matrix2d R;
  R << std::cos(0.3), -std::sin(0.3), std::sin(0.3), std::cos(0.3);
  EXPECT_NEAR(chartMetricEnergy(p, (uv * R.transpose()).eval(), ParamMetric::kStretch), 2.0, 1e-12);
  uv(2, 0) = -1;  // flips face 0
  EXPECT_TRUE(std::isinf(chartMetricEnergy(p, uv, ParamMetric::kStretch)));
}

TEST(ChartEnergy, NormalizedOptionsGiveOneAtTheReference) {
  ChartProblem const p = smallProblem();
  MatrixX2d const uv = randomValidUv(p, 9);
  EnergyOptions const eo = normalizedEnergyOptions(p, uv, ParamMetric::kLinear, 0.25);
  EXPECT_NEAR(chartEnergy(p, uv, ParamMetric::kLinear, eo), 1.25, 1e-12);
}

}  // namespace
}  // namespace sigparam
