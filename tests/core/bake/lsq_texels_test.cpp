// Least-squares texels (bake/lsq_texels.h): exact on signals the bilinear reconstruction can hold,
// never worse than point samples, the same whatever the thread count.
#include "sigparam/bake/lsq_texels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>

#include "sigparam/bake/bake.h"
#include "sigparam/eval/sae.h"
#include "sigparam/metric/face_tensors.h"
#include "sigparam/metric/lattice_signal.h"
#include "sigparam/signal/analytic_signal.h"

namespace sigparam {
namespace {

constexpr int kSize = 48;

// An n×n grid of the rectangle [x0, x0 + 1] × [0, 1] (z = 0), two triangles per cell, its UVs the
// affine map uv = o + A (x − x0, y), appended to m (its own vertices: a chart of its own).
void addGridChart(Mesh& m, double x0, Eigen::Vector2d const& o, Eigen::Matrix2d const& A, int n = 4) {
  int const v0 = static_cast<int>(m.V.rows()), f0 = static_cast<int>(m.F.rows());
  m.V.conservativeResize(v0 + (n + 1) * (n + 1), 3);
  m.UV.conservativeResize(v0 + (n + 1) * (n + 1), 2);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      Eigen::Vector2d const q(double(i) / n, double(j) / n);
      m.V.row(v0 + j * (n + 1) + i) << x0 + q.x(), q.y(), 0;
      m.UV.row(v0 + j * (n + 1) + i) = (o + A * q).transpose();
    }
  m.F.conservativeResize(f0 + 2 * n * n, 3);
  int f = f0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      int const a = v0 + j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
}

LsqTexelOptions precise() {
  LsqTexelOptions o;
  o.tolerance = 1e-14;
  o.max_iterations = 5000;
  return o;
}

// The bilinear reconstruction at the UV of (face, bary) against the signal there, at many points of
// every face; returns the largest difference.
double largestReconstructionError(Mesh const& m, Image const& img, Signal const& s) {
  double worst = 0;
  for (int f = 0; f < m.numFaces(); ++f)
    for (int a = 0; a <= 10; ++a)
      for (int b = 0; a + b <= 10; ++b) {
        SurfacePoint p;
        p.face = f;
        p.bary = Eigen::Vector3d(10 - a - b, a, b) / 10;
        Eigen::Vector2d uv = Eigen::Vector2d::Zero();
        for (int c = 0; c < 3; ++c) uv += p.bary[c] * m.UV.row(m.F(f, c)).transpose();
        double want[4], got[4];
        s.evaluate(p, want);
        bilinear(img, uv.x(), uv.y(), got);
        for (int k = 0; k < s.channels(); ++k) worst = std::max(worst, std::abs(got[k] - want[k]));
      }
  return worst;
}

TEST(LsqTexels, ReproduceASignalBilinearInTextureSpaceExactly) {
  Mesh m;
  Eigen::Matrix2d A;
  A << 0.55, 0.05, -0.04, 0.6;  // sheared, not aligned with texel centres
  addGridChart(m, 0, Eigen::Vector2d(0.2, 0.17), A);
  // g = a bilinear function of the texel coordinates X = u W − 0.5, Y = v H − 0.5 (the UV map is
  // affine, so g is a function of the position).
  AnalyticSignal s(m, 2, [&](Eigen::Vector3d const& p, double* out) {
    Eigen::Vector2d const uv = Eigen::Vector2d(0.2, 0.17) + A * Eigen::Vector2d(p.x(), p.y());
    double const X = uv.x() * kSize - 0.5, Y = uv.y() * kSize - 0.5;
    out[0] = 0.2 + 0.008 * X + 0.006 * Y + 0.0001 * X * Y;
    out[1] = 0.9 - 0.01 * X + 0.0002 * X * Y;
  });
  TextureBakeOptions bo;
  bo.width = bo.height = kSize;
  auto img = bakeTexture(m, s, s.encoding(), bo);
  ASSERT_TRUE(img.isOk()) << img.status().toString();
  double const point_error = largestReconstructionError(m, *img, s);
  ASSERT_TRUE(solveLeastSquaresTexels(m, s, s.encoding(), *img, precise()).isOk());
  double const lsq_error = largestReconstructionError(m, *img, s);
  EXPECT_LE(lsq_error, 1e-9) << "point samples: " << point_error;
  // The point samples are exact inside but not at the border, where the gutter continues the
  // signal from inside a triangle: the test can tell the two apart.
  EXPECT_GT(point_error, 1e-6);
}

// LsqTexelOptions::lattice: faces small enough take their lattice's subvertices (the 8-fold one
// here, or for smaller faces the 4-, 2- and 1-fold ones), which a lattice signal answers from the
// tensors' samples. The signal it wraps here is wrong everywhere, so an exact reproduction shows
// that every quadrature point came from the samples.
TEST(LsqTexels, OnTheLatticeReproduceABilinearSignalExactlyFromTheTensorsSamples) {
  // (grid cells, texture size): faces of about 1.4, 0.34, 0.085 and 0.021 texels, L = 5, 3, 2, 1.
  for (auto [cells, size] : {std::pair{16, kSize}, {32, kSize}, {32, kSize / 2}, {64, kSize / 2}}) {
    SCOPED_TRACE(std::to_string(cells) + " cells at " + std::to_string(size));
    Mesh m;
    Eigen::Matrix2d A;
    A << 0.55, 0.05, -0.04, 0.6;
    addGridChart(m, 0, Eigen::Vector2d(0.2, 0.17), A, cells);
    int const W = size;
    AnalyticSignal s(m, 2, [&](Eigen::Vector3d const& p, double* out) {
      Eigen::Vector2d const uv = Eigen::Vector2d(0.2, 0.17) + A * Eigen::Vector2d(p.x(), p.y());
      double const X = uv.x() * W - 0.5, Y = uv.y() * W - 0.5;
      out[0] = 0.2 + 0.008 * X + 0.006 * Y + 0.0001 * X * Y;
      out[1] = 0.9 - 0.01 * X + 0.0002 * X * Y;
    });
    AnalyticSignal const wrong(m, 2, [](Eigen::Vector3d const&, double* out) { out[0] = out[1] = 0.5; });
    TensorOptions to;
    to.keep_samples = true;
    auto tensors = computeFaceTensors(m, s, to);
    ASSERT_TRUE(tensors.isOk()) << tensors.status().toString();
    auto const cached = makeLatticeSignal(wrong, *tensors->samples);
    TextureBakeOptions bo;
    bo.width = bo.height = size;
    auto img = bakeTexture(m, s, s.encoding(), bo);
    ASSERT_TRUE(img.isOk()) << img.status().toString();
    Image const warm = *img;
    LsqTexelOptions o = precise();
    o.lattice = tensors->samples->N;
    ASSERT_TRUE(solveLeastSquaresTexels(m, *cached, s.encoding(), *img, o).isOk());
    EXPECT_LE(largestReconstructionError(m, *img, s), 1e-9);
    // Without the lattice the same faces take centroids, which only the wrong signal answers.
    Image off = warm;
    ASSERT_TRUE(solveLeastSquaresTexels(m, *cached, s.encoding(), off, precise()).isOk());
    EXPECT_GT(largestReconstructionError(m, off, s), 0.01);
    // The same on more threads, bit for bit.
    Image two = warm;
    o.threads = 3;
    ASSERT_TRUE(solveLeastSquaresTexels(m, *cached, s.encoding(), two, o).isOk());
    EXPECT_EQ(two.data, img->data);
  }
}

TEST(LsqTexels, ReproduceALinearSignalOnBothSidesOfAChartBorder) {
  // Two charts meeting at x = 1 on the surface, apart in UV (B mirrored in v), a signal linear in
  // the position: affine in each chart's UVs, so both charts hold it exactly up to their border.
  Mesh m;
  Eigen::Matrix2d A, B;
  A << 0.35, 0.0, 0.0, 0.5;
  B << 0.0, 0.3, -0.45, 0.0;  // rotated by 90°
  addGridChart(m, 0, Eigen::Vector2d(0.08, 0.2), A);
  addGridChart(m, 1, Eigen::Vector2d(0.55, 0.75), B);
  AnalyticSignal s(m, 3, [](Eigen::Vector3d const& p, double* out) {
    out[0] = 0.3 + 0.2 * p.x() + 0.1 * p.y();
    out[1] = 0.5 - 0.15 * p.x();
    out[2] = 0.1 + 0.3 * p.y();
  });
  TextureBakeOptions bo;
  bo.width = bo.height = kSize;
  auto img = bakeTexture(m, s, s.encoding(), bo);
  ASSERT_TRUE(img.isOk()) << img.status().toString();
  ASSERT_TRUE(solveLeastSquaresTexels(m, s, s.encoding(), *img, precise()).isOk());
  EXPECT_LE(largestReconstructionError(m, *img, s), 1e-9);
}

// A curved signal on a sheared chart, and its point samples at size².
struct ShearedChart {
  static Mesh make() {
    Mesh m;
    Eigen::Matrix2d A;
    A << 0.7, 0.1, -0.1, 0.75;
    addGridChart(m, 0, Eigen::Vector2d(0.1, 0.12), A, 8);
    return m;
  }
  Result<Image> pointSamples(int size) const {
    TextureBakeOptions bo;
    bo.width = bo.height = size;
    return bakeTexture(m, s, s.encoding(), bo);
  }
  Mesh m = make();
  // Three channels, so that the solve runs each of them (at once on several threads when small).
  AnalyticSignal s{m, 3, [](Eigen::Vector3d const& p, double* out) {
                     out[0] = 0.5 + 0.4 * std::sin(7 * p.x()) * std::cos(5 * p.y());
                     out[1] = 0.5 + 0.3 * std::cos(6 * p.x() + 2 * p.y());
                     out[2] = 0.4 + 0.5 * p.x() * p.y() * p.y();
                   }};
};

TEST(LsqTexels, LowerTheSaeOfPointSamplesAndDoNotDependOnThreads) {
  // At a coarse size: least squares beats point samples on the SAE (measured at independent random
  // points), and two thread counts give the same texels.
  ShearedChart const c;
  auto point = c.pointSamples(16);
  ASSERT_TRUE(point.isOk());
  Image one = *point, two = *point;
  LsqTexelOptions o;
  o.threads = 1;
  ASSERT_TRUE(solveLeastSquaresTexels(c.m, c.s, c.s.encoding(), one, o).isOk());
  o.threads = 2;
  ASSERT_TRUE(solveLeastSquaresTexels(c.m, c.s, c.s.encoding(), two, o).isOk());
  EXPECT_EQ(one.data, two.data);
  SaeOptions so;
  so.samples = 100000;
  auto sae_point = measureSae(c.m, *point, c.s.encoding(), c.s, so);
  auto sae_lsq = measureSae(c.m, one, c.s.encoding(), c.s, so);
  ASSERT_TRUE(sae_point.isOk() && sae_lsq.isOk());
  EXPECT_LT(sae_lsq->rms, 0.8 * sae_point->rms) << "point " << sae_point->rms << ", lsq " << sae_lsq->rms;
}

// At 256² the quadrature has about 550k points, shot in several sets of blocks (one set added
// into the normal equations beside the next one's shots; four blocks per set on one thread, eight on
// two or three), and the solver sums more than one block of 4,096 unknowns: the same texels on one,
// two and three threads. At 256² the 35k unknowns are few enough for the three channels to be
// solved at once on two or three threads (each one's loops in turn), at 512² the 140k are not (the
// channels in turn, each loop's blocks on the threads); one thread takes the second way at both.
TEST(LsqTexels, ManyBlocksGiveTheSameTexelsOnAnyThreads) {
  ShearedChart const c;
  for (int size : {256, 512}) {
    auto point = c.pointSamples(size);
    ASSERT_TRUE(point.isOk());
    Image one = *point;
    LsqTexelOptions o;
    o.threads = 1;
    ASSERT_TRUE(solveLeastSquaresTexels(c.m, c.s, c.s.encoding(), one, o).isOk());
    EXPECT_NE(one.data, point->data);
    for (int threads : {2, 3}) {
      Image other = *point;
      o.threads = threads;
      ASSERT_TRUE(solveLeastSquaresTexels(c.m, c.s, c.s.encoding(), other, o).isOk());
      EXPECT_EQ(other.data, one.data) << size << "², " << threads << " threads";
    }
  }
}

// Quantization-aware rounding (LsqTexelOptions::quantize_bits = 8): every solved texel is an exact
// 8-bit level; starting from nearest rounding it only takes moves that lower the objective, so the
// SAE of the quantized texture is at most nearest rounding's (here measurably lower: a smooth
// signal of small amplitude, where one level is a large part of the error); no thread dependence.
TEST(LsqTexels, QuantizationAwareRoundingBeatsNearestRounding) {
  Mesh m;
  Eigen::Matrix2d A;
  A << 0.7, 0.1, -0.1, 0.75;
  addGridChart(m, 0, Eigen::Vector2d(0.1, 0.12), A, 8);
  AnalyticSignal s(m, 1, [](Eigen::Vector3d const& p, double* out) {
    out[0] = 0.5 + 0.01 * std::sin(3 * p.x()) * std::cos(2 * p.y());  // a few 8-bit levels
  });
  TextureBakeOptions bo;
  bo.width = bo.height = 64;
  auto point = bakeTexture(m, s, s.encoding(), bo);
  ASSERT_TRUE(point.isOk());
  Image nearest = *point, aware = *point, aware2 = *point;
  LsqTexelOptions o;
  ASSERT_TRUE(solveLeastSquaresTexels(m, s, s.encoding(), nearest, o).isOk());
  quantizeImage(nearest, 8);
  o.quantize_bits = 8;
  o.threads = 1;
  ASSERT_TRUE(solveLeastSquaresTexels(m, s, s.encoding(), aware, o).isOk());
  o.threads = 2;
  ASSERT_TRUE(solveLeastSquaresTexels(m, s, s.encoding(), aware2, o).isOk());
  EXPECT_EQ(aware.data, aware2.data);
  Image requantized = aware;
  quantizeImage(requantized, 8);  // the solved texels are on the levels already: nothing they hold changes
  SaeOptions so;
  so.samples = 200000;
  auto sae_nearest = measureSae(m, nearest, s.encoding(), s, so);
  auto sae_aware = measureSae(m, aware, s.encoding(), s, so);
  auto sae_requantized = measureSae(m, requantized, s.encoding(), s, so);
  ASSERT_TRUE(sae_nearest.isOk() && sae_aware.isOk() && sae_requantized.isOk());
  EXPECT_EQ(sae_requantized->rms, sae_aware->rms);
  std::printf("8-bit: nearest %.6f, aware %.6f\n", sae_nearest->rms, sae_aware->rms);
  EXPECT_LT(sae_aware->rms, 0.9 * sae_nearest->rms);
  o.quantize_bits = 12;
  EXPECT_EQ(solveLeastSquaresTexels(m, s, s.encoding(), aware, o).code(), StatusCode::kInvalidArgument);
}

// The quadrature is densest while its points stay within the budget: the budget over the charts'
// area in texels, clamped to [points_per_texel, max_points_per_texel].
TEST(LsqTexels, QuadratureDensityFollowsThePointBudget) {
  Mesh m;
  addGridChart(m, 0, Eigen::Vector2d(0.1, 0.1), Eigen::Matrix2d::Identity() * 0.5);  // UV area 1/4
  LsqTexelOptions o;
  o.points_per_texel = 4;
  o.max_points_per_texel = 16;
  o.quadrature_points = 0.25 * 64 * 64 * 10;  // 10 points per texel at 64²
  EXPECT_NEAR(quadratureDensity(m, 64, 64, o), 10.0, 1e-9);
  EXPECT_NEAR(quadratureDensity(m, 32, 32, o), 16.0, 1e-9);   // 40 per texel: capped
  EXPECT_NEAR(quadratureDensity(m, 256, 256, o), 4.0, 1e-9);  // 0.625 per texel: the floor
  o.max_points_per_texel = 2;  // below the floor: the floor
  EXPECT_NEAR(quadratureDensity(m, 64, 64, o), 4.0, 1e-9);
  // The denser quadrature of a small texture is a closer fit of the surface integral: a signal
  // with detail inside a texel is reconstructed with a lower SAE (other points than the quadrature's).
  AnalyticSignal s(m, 1, [](Eigen::Vector3d const& p, double* out) { out[0] = 0.5 + 0.4 * std::sin(12 * p.x()) * std::cos(10 * p.y()); });
  SaeOptions so;
  so.samples = 200000;
  double rms[2];
  for (int i = 0; i < 2; ++i) {
    LsqTexelOptions q;
    q.max_points_per_texel = i == 0 ? 4 : 16;
    TextureBakeOptions bo;
    bo.width = bo.height = 16;
    Result<Image> img = bakeTexture(m, s, s.encoding(), bo);
    ASSERT_TRUE(img.isOk());
    ASSERT_TRUE(solveLeastSquaresTexels(m, s, s.encoding(), *img, q).isOk());
    auto sae = measureSae(m, *img, s.encoding(), s, so);
    ASSERT_TRUE(sae.isOk());
    rms[i] = sae->rms;
  }
  std::printf("16x16: 4 points per texel %.6f, 16 %.6f\n", rms[0], rms[1]);
  EXPECT_LT(rms[1], 0.97 * rms[0]);  // 6.5 % lower when written
}

TEST(LsqTexels, RefusesBadInputAndHonoursCancel) {
  Mesh m;
  addGridChart(m, 0, Eigen::Vector2d(0.1, 0.1), Eigen::Matrix2d::Identity() * 0.5);
  AnalyticSignal s(m, 1, [](Eigen::Vector3d const& p, double* out) { out[0] = p.x(); });
  Image wrong(16, 16, 2);
  EXPECT_EQ(solveLeastSquaresTexels(m, s, s.encoding(), wrong, {}).code(), StatusCode::kInvalidArgument);
  Image img(16, 16, 1);
  LsqTexelOptions bad;
  bad.points_per_texel = 0;
  EXPECT_EQ(solveLeastSquaresTexels(m, s, s.encoding(), img, bad).code(), StatusCode::kInvalidArgument);
  bad = {};
  bad.max_points_per_texel = 0.5;
  EXPECT_EQ(solveLeastSquaresTexels(m, s, s.encoding(), img, bad).code(), StatusCode::kInvalidArgument);
  bad = {};
  bad.quadrature_points = -1;
  EXPECT_EQ(solveLeastSquaresTexels(m, s, s.encoding(), img, bad).code(), StatusCode::kInvalidArgument);
  for (int lattice : {-8, 3, 12, 8192}) {  // not a power of two up to 4096
    bad = {};
    bad.lattice = lattice;
    EXPECT_EQ(solveLeastSquaresTexels(m, s, s.encoding(), img, bad).code(), StatusCode::kInvalidArgument) << lattice;
  }
  Mesh no_uv = m;
  no_uv.UV.resize(0, 2);
  EXPECT_EQ(solveLeastSquaresTexels(no_uv, s, s.encoding(), img, {}).code(), StatusCode::kInvalidArgument);
  Status st = solveLeastSquaresTexels(m, s, s.encoding(), img, {}, [](Progress const&) { return false; });
  EXPECT_EQ(st.code(), StatusCode::kCancelled);
}

}  // namespace
}  // namespace sigparam
