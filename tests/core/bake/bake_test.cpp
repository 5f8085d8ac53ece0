#include "sigparam/bake/bake.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <functional>

#include "sigparam/image/png_io.h"
#include "sigparam/image/raster.h"
#include "sigparam/eval/sae.h"
#include "sigparam/signal/analytic_signal.h"

namespace sigparam {
namespace {

using Eigen::Vector3d;

// An analytic signal of the surface point (core's AnalyticSignal: extrapolated barycentrics give
// points on the face's plane) that also records how far outside its triangles it was evaluated.
class FnSignal : public Signal {
 public:
  FnSignal(Mesh const& m, int ch, AnalyticSignal::Function fn)
      : m_(m), inner_(m, ch, std::move(fn), SignalEncoding{"attribute:_T", {0}, {1}}) {}
  int channels() const override { return inner_.channels(); }
  void evaluate(SurfacePoint const& p, double* out) const override {
    min_bary_ = std::min(min_bary_.load(), p.bary.minCoeff());
    Vector3d const centroid =
        (m_.V.row(m_.F(p.face, 0)) + m_.V.row(m_.F(p.face, 1)) + m_.V.row(m_.F(p.face, 2)))
            .transpose() /
        3;
    max_dist_ = std::max(max_dist_.load(), (inner_.position(p) - centroid).norm());
    inner_.evaluate(p, out);
  }
  SignalEncoding encoding() const override { return inner_.encoding(); }
  double minBary() const { return min_bary_; }
  double maxDistanceFromCentroid() const { return max_dist_; }

 private:
  Mesh const& m_;
  AnalyticSignal inner_;
  mutable std::atomic<double> min_bary_{1.0};
  mutable std::atomic<double> max_dist_{0.0};
};

// A planar disk (radius 1, z = 0) as a fan of n triangles, UV = (0.5 + r x, 0.5 + r y): one
// chart that does not fill the square.
Mesh diskChart(int n = 48, double r = 0.3) {
  Mesh m;
  m.V.resize(n + 1, 3);
  m.UV.resize(n + 1, 2);
  m.V.row(0) << 0, 0, 0;
  for (int k = 0; k < n; ++k) {
    double a = 2 * M_PI * k / n;
    m.V.row(k + 1) << std::cos(a), std::sin(a), 0;
  }
  for (int v = 0; v <= n; ++v) m.UV.row(v) << 0.5 + r * m.V(v, 0), 0.5 + r * m.V(v, 1);
  m.F.resize(n, 3);
  for (int k = 0; k < n; ++k) m.F.row(k) << 0, k + 1, (k + 1) % n + 1;
  return m;
}

double linearFn(Vector3d const& x) { return 0.3 + 0.2 * x.x() + 0.1 * x.y(); }
double quadraticFn(Vector3d const& x) {
  return 0.5 * (x.x() * x.x() + 0.5 * x.y() * x.y() + 0.3 * x.x() * x.y()) + 0.1 * x.x();
}

SignalEncoding unitEncoding() { return {"attribute:_T", {0}, {1}}; }

TEST(Bake, LinearSignalIsExactAtCoveredTexels) {
  Mesh m = diskChart();
  FnSignal sig(m, 1, [](Vector3d const& x, double* o) { o[0] = linearFn(x); });
  for (GutterFill fill : {GutterFill::kLinear, GutterFill::kExtrapolate, GutterFill::kNearest}) {
    TextureBakeOptions opt;
    opt.width = 64;
    opt.height = 48;
    opt.fill = fill;
    Result<Image> img = bakeTexture(m, sig, unitEncoding(), opt);
    ASSERT_TRUE(img.isOk()) << img.status().toString();
    Raster r = *rasterize(m, 64, 48);
    int covered = 0;
    for (int j = 0; j < 48; ++j)
      for (int i = 0; i < 64; ++i) {
        if (r.face[size_t(j) * 64 + i] < 0) continue;
        ++covered;
        Eigen::Vector2d c = texelCentre(i, j, 64, 48);
        Vector3d x((c.x() - 0.5) / 0.3, (c.y() - 0.5) / 0.3, 0);
        EXPECT_NEAR(img->at(i, j, 0), linearFn(x), 1e-12);
      }
    EXPECT_GT(covered, 800);
  }
}

// Supersampling (TextureBakeOptions::supersample): a texel inside the chart holds the mean of the
// signal at the s × s points of its square. On a quad chart of two triangles (UV = 0.1 + 0.8·(x, y))
// with g = x², that mean is the centre's value plus the points' variance, (s² − 1) / (12 s²) ·
// (1 / (0.8 W))², exactly, also where the square straddles the diagonal (the point is looked up in
// the other triangle); s = 1 is point sampling; a linear signal is unchanged by any s.
TEST(Bake, SupersamplingAveragesTheTexelsSquare) {
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  m.UV = (0.1 + 0.8 * m.V.leftCols(2).array()).matrix();
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 2, 3;
  FnSignal square(m, 1, [](Vector3d const& x, double* o) { o[0] = 0.2 + 0.5 * x.x() * x.x(); });
  FnSignal line(m, 1, [](Vector3d const& x, double* o) { o[0] = linearFn(x); });
  constexpr int W = 64;
  for (int s : {1, 2, 3, 4}) {
    TextureBakeOptions opt;
    opt.width = opt.height = W;
    opt.supersample = s;
    Result<Image> img = bakeTexture(m, square, unitEncoding(), opt);
    Result<Image> flat = bakeTexture(m, line, unitEncoding(), opt);
    ASSERT_TRUE(img.isOk() && flat.isOk());
    double const h = 1.0 / (0.8 * W);  // a texel in x
    double const variance = (double(s) * s - 1) / (12.0 * s * s) * h * h;
    int checked = 0;
    for (int j = 0; j < W; ++j)
      for (int i = 0; i < W; ++i) {
        // Texels whose square lies inside the quad (a border's are clamped onto it).
        if (i < 7 || i > W - 8 || j < 7 || j > W - 8) continue;
        Eigen::Vector2d const c = texelCentre(i, j, W, W);
        Vector3d const x((c.x() - 0.1) / 0.8, (c.y() - 0.1) / 0.8, 0);
        EXPECT_NEAR(img->at(i, j, 0), 0.2 + 0.5 * (x.x() * x.x() + variance), 1e-12) << s << " " << i << " " << j;
        EXPECT_NEAR(flat->at(i, j, 0), linearFn(x), 1e-12) << s;
        ++checked;
      }
    EXPECT_EQ(checked, (W - 14) * (W - 14));
  }
  TextureBakeOptions bad;
  bad.supersample = 9;
  EXPECT_EQ(bakeTexture(m, line, unitEncoding(), bad).status().code(), StatusCode::kInvalidArgument);
}

// Max reconstruction error of the (unquantized) texture at points of the chart whose distance to
// the chart's border is within [d0, d1) texels (texel = 1/W in UV).
double maxErrorInBand(Mesh const& m, Image const& img, std::function<double(Vector3d const&)> fn,
                      double d0, double d1) {
  int const n = m.numFaces();
  double worst = 0;
  double const h3 = 1.0 / img.width / 0.3;  // a texel in 3-D units
  double const apothem = std::cos(M_PI / n);
  for (int k = 0; k < n; ++k) {
    Vector3d a = m.V.row(k + 1).transpose(), b = m.V.row((k + 1) % n + 1).transpose();
    for (int s = 1; s < 40; ++s) {
      Vector3d e = a + (b - a) * (s / 40.0);  // on the border edge
      for (int q = 0; q < 8; ++q) {
        double d = (d0 + (d1 - d0) * q / 8.0) * h3;  // inward distance
        Vector3d x = e * (1 - d / apothem);
        double uv[2] = {0.5 + 0.3 * x.x(), 0.5 + 0.3 * x.y()};
        double rec;
        bilinear(img, uv[0], uv[1], &rec);
        worst = std::max(worst, std::abs(rec - fn(x)));
      }
    }
  }
  return worst;
}

// Linear signal: with extrapolated gutters (either kind) the bilinear reconstruction is exact up to
// the border; with nearest-texel copies the last texel before the border carries a first-order
// error, about |grad| * (up to a texel) — here |grad| = |(0.2, 0.1)| / 0.3 = 0.745 per UV unit, a
// texel 1/64.
TEST(Bake, ExtrapolatedGutterRemovesFirstOrderBorderError) {
  Mesh m = diskChart();
  FnSignal sig(m, 1, [](Vector3d const& x, double* o) { o[0] = linearFn(x); });
  TextureBakeOptions opt;
  opt.width = opt.height = 64;
  Image lin = *bakeTexture(m, sig, unitEncoding(), opt);
  EXPECT_LT(maxErrorInBand(m, lin, linearFn, 0.0, 1.5), 1e-12);
  opt.fill = GutterFill::kExtrapolate;
  Image ext = *bakeTexture(m, sig, unitEncoding(), opt);
  opt.fill = GutterFill::kNearest;
  Image nea = *bakeTexture(m, sig, unitEncoding(), opt);
  double const e_ext = maxErrorInBand(m, ext, linearFn, 0.0, 1.5);
  double const e_nea = maxErrorInBand(m, nea, linearFn, 0.0, 1.5);
  double const e_ext_in = maxErrorInBand(m, ext, linearFn, 2.0, 10.0);
  double const e_nea_in = maxErrorInBand(m, nea, linearFn, 2.0, 10.0);
  std::printf(
      "linear border band max error: extrapolate %.3g, nearest %.3g (interior %.3g, %.3g)\n", e_ext,
      e_nea, e_ext_in, e_nea_in);
  double const grad_texel = std::hypot(0.2, 0.1) / 0.3 / 64;  // signal change per texel
  EXPECT_LT(e_ext, 1e-12);
  EXPECT_GT(e_nea, 0.3 * grad_texel);
  EXPECT_LT(e_nea, 1.5 * grad_texel);
  EXPECT_LT(e_ext_in, 1e-12);
  EXPECT_LT(e_nea_in, 1e-12);
}

// SAE of a quadratic signal against texture size (16-bit). Interior bilinear error is O(h^2); the
// nearest-copy gutter adds a band of width ~h/2 with O(h) error, i.e. O(h^3) integrated squared
// error, so its RMS falls as h^1.5 (ratio 2^1.5 = 2.83 per doubling) while extrapolation keeps
// h^2 (ratio 4). 16-bit quantization adds an error floor of ~3e-6 (step 1.1/65535 = 1.7e-5, RMS
// step/sqrt(12), less after bilinear averaging) in quadrature; with the disk of UV radius 0.3 it
// took the 256 -> 512 ratio down to 3.49, so the disk has UV radius 0.2 (curvature per texel
// x 2.25): expected ratios ~3.95 and ~3.9 with extrapolation, ~2.9 and ~2.8 with nearest copies.
// The one-sided linear continuation (kLinear) drops the quadratic term over at most ~1.5 texels
// outside the border: an O(h^2) error on a band of width O(h), so it converges like extrapolation.
TEST(Bake, SaeConvergesQuadraticallyOnlyWithExtrapolatedGutter) {
  Mesh m = diskChart(64, 0.2);
  FnSignal sig(m, 1, [](Vector3d const& x, double* o) { o[0] = quadraticFn(x); });
  SignalEncoding enc{"attribute:_T", {-0.1}, {1.0}};
  double sae[3][3];
  int const sizes[3] = {128, 256, 512};
  GutterFill const fills[3] = {GutterFill::kExtrapolate, GutterFill::kNearest, GutterFill::kLinear};
  for (int mode = 0; mode < 3; ++mode) {
    for (int s = 0; s < 3; ++s) {
      TextureBakeOptions opt;
      opt.width = opt.height = sizes[s];
      opt.fill = fills[mode];
      Image img = *bakeTexture(m, sig, enc, opt);
      quantizeImage(img, 16);
      Result<SaeResult> r = measureSae(m, img, enc, sig, SaeOptions{});
      ASSERT_TRUE(r.isOk());
      sae[mode][s] = r->rms;
    }
  }
  double const re1 = sae[0][0] / sae[0][1], re2 = sae[0][1] / sae[0][2];
  double const rn1 = sae[1][0] / sae[1][1], rn2 = sae[1][1] / sae[1][2];
  std::printf("SAE extrapolate: %.4g %.4g %.4g (ratios %.3f %.3f)\n", sae[0][0], sae[0][1],
              sae[0][2], re1, re2);
  std::printf("SAE nearest:     %.4g %.4g %.4g (ratios %.3f %.3f)\n", sae[1][0], sae[1][1],
              sae[1][2], rn1, rn2);
  double const rl1 = sae[2][0] / sae[2][1], rl2 = sae[2][1] / sae[2][2];
  std::printf("SAE linear:      %.4g %.4g %.4g (ratios %.3f %.3f)\n", sae[2][0], sae[2][1],
              sae[2][2], rl1, rl2);
  EXPECT_GT(rl1, 3.6);
  EXPECT_GT(rl2, 3.5);
  EXPECT_LT(sae[2][2], sae[1][2] / 2);
  EXPECT_GT(re1, 3.6);
  EXPECT_GT(re2, 3.5);
  EXPECT_LT(rn1, 3.2);
  EXPECT_LT(rn2, 3.2);
  EXPECT_LT(sae[0][2], sae[1][2] / 2);
}

// A chart whose border is a crease of the signal (the signal jumps there, as the normal does at a
// sharp edge of fandisk): the gutter texels of kExtrapolate evaluate the signal past the border
// and read the other side's value, which bilinear filtering then mixes into the chart's last half
// texel; kLinear continues the chart side's own signal and keeps the reconstruction exact.
TEST(Bake, LinearGutterDoesNotReadAcrossACreaseAtTheBorder) {
  Mesh m = diskChart();
  // Inside the disk (|x| <= 1) a linear function; outside it, 1 higher.
  auto fn = [](Vector3d const& x) { return linearFn(x) + (x.norm() > 1.0 + 1e-9 ? 1.0 : 0.0); };
  FnSignal sig(m, 1, [&](Vector3d const& x, double* o) { o[0] = fn(x); });
  SignalEncoding const enc{"attribute:_T", {0}, {2}};
  TextureBakeOptions opt;
  opt.width = opt.height = 64;
  opt.fill = GutterFill::kLinear;
  Image lin = *bakeTexture(m, sig, enc, opt);
  opt.fill = GutterFill::kExtrapolate;
  Image ext = *bakeTexture(m, sig, enc, opt);
  for (Image* img : {&lin, &ext})
    for (double& v : img->data) v = decodeChannel(v, enc, 0);
  double const e_lin = maxErrorInBand(m, lin, linearFn, 0.0, 1.5);
  double const e_ext = maxErrorInBand(m, ext, linearFn, 0.0, 1.5);
  std::printf("crease at the border, max error within 1.5 texels: linear %.3g, extrapolate %.3g\n",
              e_lin, e_ext);
  EXPECT_LT(e_lin, 1e-9);
  EXPECT_GT(e_ext, 0.3);  // a good part of the jump of 1
}

// Two axis-aligned rectangular charts, A = [a0, a1] and B = [b0, b1] in UV (corners (u, v)), each of
// two triangles, on the 3-D planes z = 0 (A) and z = 1 (B): a signal of z tells them apart.
Mesh twoRectangleCharts(Eigen::Vector2d a0, Eigen::Vector2d a1, Eigen::Vector2d b0, Eigen::Vector2d b1) {
  Mesh m;
  m.V.resize(8, 3);
  m.UV.resize(8, 2);
  m.UV << a0.x(), a0.y(), a1.x(), a0.y(), a1.x(), a1.y(), a0.x(), a1.y(),  //
      b0.x(), b0.y(), b1.x(), b0.y(), b1.x(), b1.y(), b0.x(), b1.y();
  for (int v = 0; v < 8; ++v) m.V.row(v) << m.UV(v, 0), m.UV(v, 1), v < 4 ? 0.0 : 1.0;
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7;
  return m;
}

TEST(Bake, NearestChartWinsInTheGapAndEveryTexelIsFilled) {
  // Two square charts side by side; signal 0.25 + 0.5 z tells them apart.
  Mesh const m = twoRectangleCharts({0.1, 0.1}, {0.45, 0.9}, {0.5, 0.1}, {0.9, 0.9});
  FnSignal sig(m, 1, [](Vector3d const& x, double* o) { o[0] = 0.25 + 0.5 * x.z(); });
  TextureBakeOptions opt;
  opt.width = opt.height = 64;
  opt.gutter = 3;
  Image img = *bakeTexture(m, sig, unitEncoding(), opt);
  int const j = 32;
  EXPECT_NEAR(img.at(29, j, 0), 0.25, 1e-12);  // centre u = .461: .7 texels from A, 2.5 from B
  EXPECT_NEAR(img.at(30, j, 0), 0.75, 1e-12);  // u = .477: 1.70 texels from A, 1.50 from B
  EXPECT_NEAR(img.at(31, j, 0), 0.75, 1e-12);  // u = .492: 0.5 from B
  for (double c : img.data)  // all filled, no blend (up to rounding of the linear continuation)
    EXPECT_TRUE(std::abs(c - 0.25) < 1e-12 || std::abs(c - 0.75) < 1e-12) << c;
}

TEST(Bake, AGutterTexelHoldsTheChartWhoseLookupsReadIt) {
  // Texel (32, 32), centre (32.5, 32.5) in texel units: chart A's corner is 0.9 texels from it in
  // both axes (Euclidean 1.27: bilinear lookups near that corner read it), chart B's edge 1.05 to
  // its right (Euclidean nearer, but no lookup inside B reads it). It holds A's signal.
  Mesh const m = twoRectangleCharts(Eigen::Vector2d(20, 20) / 64, Eigen::Vector2d(31.6, 31.6) / 64,
                                    Eigen::Vector2d(33.55, 20) / 64, Eigen::Vector2d(45, 45) / 64);
  FnSignal sig(m, 1, [](Vector3d const& x, double* o) { o[0] = 0.25 + 0.5 * x.z(); });
  TextureBakeOptions opt;
  opt.width = opt.height = 64;
  opt.gutter = 2;
  Image img = *bakeTexture(m, sig, unitEncoding(), opt);
  EXPECT_NEAR(img.at(32, 32, 0), 0.25, 1e-12);  // A's, though B is nearer
  EXPECT_NEAR(img.at(32, 33, 0), 0.75, 1e-12);  // below A's corner's reach: B's, the nearest
  EXPECT_NEAR(img.at(33, 32, 0), 0.75, 1e-12);  // centre 33.5, 0.05 from B
}

TEST(Bake, FarExtrapolationIsClampedAndThreadsDoNotChangeTheImage) {
  // A triangle smaller than a texel with a wide gutter: barycentrics of far texels are pulled back.
  Mesh m;
  m.V.resize(3, 3);
  m.UV.resize(3, 2);
  m.UV << 0.5, 0.5, 0.5 + 0.4 / 64, 0.5, 0.5, 0.5 + 0.4 / 64;
  for (int v = 0; v < 3; ++v) m.V.row(v) << m.UV(v, 0) * 64, m.UV(v, 1) * 64, 0;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  FnSignal sig(m, 1, [](Vector3d const& x, double* o) { o[0] = 0.1 * x.x() - 3.0; });
  TextureBakeOptions opt;
  opt.width = opt.height = 64;
  opt.gutter = 8;
  opt.fill = GutterFill::kExtrapolate;
  Image img = *bakeTexture(m, sig, SignalEncoding{"attribute:_T", {-1}, {1}}, opt);
  // Longest edge L = 0.4 * sqrt(2) (3-D units = texels here), centroid-to-vertex <= 0.3: every
  // point is within L + 0.3 of the centroid although gutter texels reach 8 texels away.
  double const L = 0.4 * std::sqrt(2.0);
  EXPECT_LE(sig.maxDistanceFromCentroid(), L + 0.3);
  EXPECT_GT(sig.maxDistanceFromCentroid(), 0.9 * L);  // extrapolation did happen, up to the limit
  EXPECT_LT(sig.minBary(), -1.0);
  for (double c : img.data) EXPECT_TRUE(std::isfinite(c));
  // kLinear samples inside the triangle only and continues linearly to the same pulled-back
  // points: for this linear signal, the same image.
  FnSignal sig2(m, 1, [](Vector3d const& x, double* o) { o[0] = 0.1 * x.x() - 3.0; });
  opt.fill = GutterFill::kLinear;
  Image lin = *bakeTexture(m, sig2, SignalEncoding{"attribute:_T", {-1}, {1}}, opt);
  EXPECT_GE(sig2.minBary(), -1e-12);
  ASSERT_EQ(lin.data.size(), img.data.size());
  for (size_t i = 0; i < img.data.size(); ++i) EXPECT_NEAR(lin.data[i], img.data[i], 1e-9);

  Mesh d = diskChart();
  FnSignal q(d, 1, [](Vector3d const& x, double* o) { o[0] = quadraticFn(x); });
  TextureBakeOptions o1;
  o1.width = 200;
  o1.height = 130;
  TextureBakeOptions o2 = o1;
  o2.threads = 2;
  EXPECT_EQ(bakeTexture(d, q, unitEncoding(), o1)->data,
            bakeTexture(d, q, unitEncoding(), o2)->data);
}

// A sliver chart thinner than a texel, lying between texel centres (no covered centre at all):
// its bilinear footprint is still extrapolated, so a linear signal reconstructs exactly on it.
// The gutter option widens the extrapolated band: texels up to `gutter` texels away are exact,
// beyond it they are nearest copies.
TEST(Bake, SliverWithoutCoveredCentreAndGutterWidth) {
  Mesh m;
  m.V.resize(4, 3);
  m.UV.resize(4, 2);
  // v between the centres of rows 31 and 32 of 64 (0.4921875 and 0.5078125), 0.3 texel thick.
  double const v0 = 0.5 - 0.15 / 64, v1 = 0.5 + 0.15 / 64;
  m.UV << 0.2, v0, 0.8, v0, 0.8, v1, 0.2, v1;
  for (int v = 0; v < 4; ++v) m.V.row(v) << m.UV(v, 0) * 3, m.UV(v, 1) * 3, 0;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 2, 3;
  auto fn = [](Vector3d const& x) { return 0.4 + 0.05 * x.x() + 0.3 * (x.y() - 1.5); };
  FnSignal sig(m, 1, [&](Vector3d const& x, double* o) { o[0] = fn(x); });
  TextureBakeOptions opt;
  opt.width = opt.height = 64;
  opt.gutter = 4;
  Image img = *bakeTexture(m, sig, unitEncoding(), opt);
  EXPECT_EQ(rasterize(m, 64, 64)->face, std::vector<int>(64 * 64, -1));
  double worst = 0;
  for (int k = 0; k <= 100; ++k) {
    double u = 0.21 + 0.58 * k / 100, v = v0 + (v1 - v0) * ((k * 37) % 101) / 100.0;
    double rec;
    bilinear(img, u, v, &rec);
    worst = std::max(worst, std::abs(rec - fn(Vector3d(3 * u, 3 * v, 0))));
  }
  EXPECT_LT(worst, 1e-12);
  // Column 32 (u = 0.5078): rows 28..35 are within 4 texels of the sliver (row 28: 3.35 texels
  // from v0) and hold the extrapolated linear value; rows 26 (5.35 texels) and 37 are copies.
  auto expected = [&](int j) { return fn(Vector3d(3 * (32.5 / 64), 3 * ((j + 0.5) / 64), 0)); };
  for (int j = 28; j <= 35; ++j) EXPECT_NEAR(img.at(32, j, 0), expected(j), 1e-12) << j;
  EXPECT_GT(std::abs(img.at(32, 26, 0) - expected(26)), 1e-3);
  EXPECT_GT(std::abs(img.at(32, 37, 0) - expected(37)), 1e-3);
  EXPECT_EQ(img.at(32, 26, 0), img.at(32, 27, 0));  // copied from the nearest filled texel
}

TEST(Bake, RejectsBadInputAndHonoursCancel) {
  Mesh m = diskChart();
  FnSignal sig(m, 1, [](Vector3d const& x, double* o) { o[0] = linearFn(x); });
  TextureBakeOptions opt;
  Mesh no_uv = m;
  no_uv.UV.resize(0, 2);
  EXPECT_EQ(bakeTexture(no_uv, sig, unitEncoding(), opt).status().code(),
            StatusCode::kInvalidArgument);
  Mesh nan_uv = m;
  nan_uv.UV(3, 0) = std::nan("");
  EXPECT_EQ(bakeTexture(nan_uv, sig, unitEncoding(), opt).status().code(),
            StatusCode::kInvalidArgument);
  opt.width = 0;
  EXPECT_EQ(bakeTexture(m, sig, unitEncoding(), opt).status().code(), StatusCode::kInvalidArgument);
  opt.width = 1 << 20;
  EXPECT_EQ(bakeTexture(m, sig, unitEncoding(), opt).status().code(),
            StatusCode::kResourceExhausted);
  opt.width = 64;
  EXPECT_EQ(bakeTexture(m, sig, SignalEncoding{"x", {0, 0}, {1, 1}}, opt).status().code(),
            StatusCode::kInvalidArgument);
  int calls = 0;
  Result<Image> c = bakeTexture(m, sig, unitEncoding(), opt, [&](Progress const& p) {
    EXPECT_EQ(p.stage, "bake");
    return ++calls < 2;
  });
  EXPECT_EQ(c.status().code(), StatusCode::kCancelled);
}

}  // namespace
}  // namespace sigparam
