#include "sigparam/eval/sae.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>

#include "sigparam/bake/bake.h"
#include "sigparam/image/image.h"
#include "sigparam/signal/analytic_signal.h"

namespace sigparam {
namespace {

using Eigen::Vector3d;

// Analytic test signals of the 3-D point, encoded lo 0 hi 1.
AnalyticSignal fnSignal(Mesh const& m, int channels, AnalyticSignal::Function fn) {
  return AnalyticSignal(m, channels, std::move(fn), SignalEncoding{"attribute:_T", {}, {}});
}

// Unit square in 3-D (z = 0) with UV = (0.1 + 0.8 x, 0.1 + 0.8 y), two faces of areas 1/2 each,
// or (uneven) faces of areas 1/4 and 3/4.
Mesh square(bool uneven = false) {
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  if (uneven) m.V.row(3) << 0, 0.5, 0;  // face 1 = (0, 2, 3): area 1/4; face 0: 1/2
  m.UV.resize(4, 2);
  for (int v = 0; v < 4; ++v) m.UV.row(v) << 0.1 + 0.8 * m.V(v, 0), 0.1 + 0.8 * m.V(v, 1);
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 2, 3;
  return m;
}

TEST(Sae, SamplesAreUniformByAreaAndDeterministic) {
  Mesh m = square(true);  // areas 1/2 and 1/4
  std::vector<SurfacePoint> a = samplePointsByArea(m, 200000, 1);
  std::vector<SurfacePoint> b = samplePointsByArea(m, 200000, 1);
  std::vector<SurfacePoint> c = samplePointsByArea(m, 200000, 2);
  int on1 = 0;
  Vector3d mean = Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    on1 += a[i].face == 1;
    mean += a[i].bary;
    ASSERT_EQ(a[i].face, b[i].face);
    ASSERT_EQ(a[i].bary, b[i].bary);
    ASSERT_GE(a[i].bary.minCoeff(), 0.0);
    ASSERT_NEAR(a[i].bary.sum(), 1.0, 1e-15);
  }
  mean /= double(a.size());
  EXPECT_NEAR(on1 / 200000.0, 1.0 / 3, 0.005);  // 3 sigma ~ 0.003
  EXPECT_NEAR(mean.x(), 1.0 / 3, 0.003);
  EXPECT_NEAR(mean.y(), 1.0 / 3, 0.003);
  int same = 0;
  for (size_t i = 0; i < 1000; ++i) same += a[i].bary == c[i].bary;
  EXPECT_LT(same, 5);  // another seed, other points
}

// A constant texture against a constant truth: the SAE is known exactly (3 channels, decoded).
TEST(Sae, ConstantOffsetGivesTheExactNorm) {
  Mesh m = square();
  AnalyticSignal const truth = fnSignal(m, 3, [](Vector3d const&, double* o) { o[0] = 0.2, o[1] = -0.1, o[2] = 0.5; });
  SignalEncoding enc{"normal", {-1, -1, -1}, {1, 1, 1}};
  Image tex(8, 8, 3);
  for (int t = 0; t < 64; ++t)
    tex.data[3 * t] = 0.5, tex.data[3 * t + 1] = 0.5, tex.data[3 * t + 2] = 0.5;
  Result<SaeResult> r = measureSae(m, tex, enc, truth, SaeOptions{1000, 3});
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  double const expect = std::sqrt(0.2 * 0.2 + 0.1 * 0.1 + 0.5 * 0.5);  // decoded texture is 0
  EXPECT_NEAR(r->rms, expect, 1e-12);
  EXPECT_NEAR(r->max, expect, 1e-12);
  EXPECT_EQ(r->samples, 1000);
  // A scalar signal is read from R of an RGB texture; a 4-channel signal cannot be read from RGB.
  AnalyticSignal const scalar = fnSignal(m, 1, [](Vector3d const&, double* o) { o[0] = 0.25; });
  SignalEncoding scalar_enc{"attribute:_T", {-1}, {1}};
  Result<SaeResult> rs = measureSae(m, tex, scalar_enc, scalar);
  ASSERT_TRUE(rs.isOk()) << rs.status().toString();
  EXPECT_NEAR(rs->rms, 0.25, 1e-12);
  // The encoding must have one lo/hi per signal channel (or a single one).
  EXPECT_EQ(measureSae(m, tex, enc, scalar).status().code(), StatusCode::kInvalidArgument);
  AnalyticSignal const four = fnSignal(m, 4, [](Vector3d const&, double* o) { o[0] = o[1] = o[2] = o[3] = 0; });
  EXPECT_EQ(measureSae(m, tex, SignalEncoding{"x", {0}, {1}}, four).status().code(),
            StatusCode::kInvalidArgument);
  Mesh no_uv = m;
  no_uv.UV.resize(0, 2);
  EXPECT_EQ(measureSae(no_uv, tex, enc, truth).status().code(), StatusCode::kInvalidArgument);
}

// A baked linear signal reconstructs exactly up to quantization: SAE ~ the quantization level.
TEST(Sae, PerfectTextureOfLinearSignalIsAtQuantizationLevel) {
  Mesh m = square();
  AnalyticSignal const sig = fnSignal(m, 3, [](Vector3d const& x, double* o) {
    o[0] = 0.3 * x.x() - 0.2 * x.y();
    o[1] = 0.5 * x.y() + 0.1;
    o[2] = -0.4 + 0.3 * x.x() + 0.2 * x.y();
  });
  SignalEncoding enc{"normal", {-1, -1, -1}, {1, 1, 1}};
  for (int bits : {8, 16}) {
    TextureBakeOptions opt;
    opt.width = opt.height = 128;
    Image img = *bakeTexture(m, sig, enc, opt);
    Result<SaeResult> exact = measureSae(m, img, enc, sig);
    quantizeImage(img, bits);
    Result<SaeResult> q = measureSae(m, img, enc, sig);
    ASSERT_TRUE(q.isOk() && exact.isOk());
    double const step = 2.0 / (bits == 8 ? 255 : 65535);  // decoded units
    std::printf("bits %d: unquantized rms %.3g; quantized rms %.4g = %.3f steps, max %.3f steps\n",
                bits, exact->rms, q->rms, q->rms / step, q->max / step);
    EXPECT_LT(exact->rms, 1e-12);
    // Each channel's rounding error <= step/2 (bilinear weights sum to 1): |err| <= sqrt(3)/2 step;
    // uniform rounding has RMS step/sqrt(12) per channel, less after bilinear averaging.
    EXPECT_LE(q->max, std::sqrt(3.0) / 2 * step * (1 + 1e-9));
    EXPECT_LT(q->rms, std::sqrt(3.0 / 12) * step);
    EXPECT_GT(q->rms, 0.2 * std::sqrt(3.0 / 12) * step);
  }
}

// A curved scalar on the uneven square, baked at 32² with point samples.
struct SineOnSquare {
  Mesh m = square(true);
  AnalyticSignal sig = fnSignal(m, 1, [](Vector3d const& x, double* o) { o[0] = std::sin(7 * x.x()) * x.y(); });
  SignalEncoding enc{"attribute:_T", {-1}, {1}};
  Image img = bake();
  Image bake() const {
    TextureBakeOptions opt;
    opt.width = opt.height = 32;
    return *bakeTexture(m, sig, enc, opt);
  }
};

TEST(Sae, ThreadCountDoesNotChangeTheResult) {
  SineOnSquare const c;
  SaeOptions a, b;
  b.threads = 2;
  Result<SaeResult> ra = measureSae(c.m, c.img, c.enc, c.sig, a), rb = measureSae(c.m, c.img, c.enc, c.sig, b);
  EXPECT_EQ(ra->rms, rb->rms);
  EXPECT_EQ(ra->max, rb->max);
  EXPECT_GT(ra->rms, 1e-4);
}

// More samples than one block of the truth's evaluation (262,144): each block's values reach their
// own samples (a wrong offset would pair a sample with another's truth and multiply the error), and
// the result is the same on one, two and three threads.
TEST(Sae, SeveralBlocksOfSamplesMeasureAsOneAndDoNotDependOnThreads) {
  SineOnSquare const c;
  SaeOptions one;
  one.samples = 600000;
  one.breakdown = true;
  one.per_face = true;
  Result<SaeResult> r1 = measureSae(c.m, c.img, c.enc, c.sig, one);
  ASSERT_TRUE(r1.isOk()) << r1.status().toString();
  // The same samples measured one by one, independently of the blocks.
  std::vector<SurfacePoint> const pts = samplePointsByArea(c.m, one.samples, one.seed);
  double sum = 0;
  for (SurfacePoint const& p : pts) {
    double truth = 0, rec = 0;
    c.sig.evaluate(p, &truth);
    double u = 0, v = 0;
    for (int k = 0; k < 3; ++k) {
      u += p.bary[k] * c.m.UV(c.m.F(p.face, k), 0);
      v += p.bary[k] * c.m.UV(c.m.F(p.face, k), 1);
    }
    bilinear(c.img, u, v, &rec);
    double const d = decodeChannel(rec, c.enc, 0) - truth;
    sum += d * d;
  }
  EXPECT_NEAR(r1->rms, std::sqrt(sum / double(pts.size())), 1e-9 * r1->rms);
  for (int threads : {2, 3}) {
    SaeOptions o = one;
    o.threads = threads;
    Result<SaeResult> r = measureSae(c.m, c.img, c.enc, c.sig, o);
    ASSERT_TRUE(r.isOk());
    EXPECT_EQ(r->rms, r1->rms) << threads;
    EXPECT_EQ(r->max, r1->max) << threads;
    EXPECT_EQ(r->face_error, r1->face_error) << threads;
    ASSERT_EQ(r->bands.size(), r1->bands.size());
    for (size_t b = 0; b < r->bands.size(); ++b) EXPECT_EQ(r->bands[b].rms, r1->bands[b].rms) << threads;
  }
}

// Per-face errors: one entry per face, the samples split by face, Σ of the estimates = rms² · area;
// a texture that is exact on one face and off by a constant on the other puts all the error there.
TEST(Sae, PerFaceErrorsSumToTheTotalAndLandOnTheirFace) {
  Mesh m = square(true);  // face 0 area 1/2, face 1 area 1/4
  AnalyticSignal const sig = fnSignal(m, 1, [](Vector3d const& x, double* o) { o[0] = std::sin(7 * x.x()) * x.y(); });
  SignalEncoding enc{"attribute:_T", {-1}, {1}};
  TextureBakeOptions opt;
  opt.width = opt.height = 32;
  Image img = *bakeTexture(m, sig, enc, opt);
  SaeOptions so;
  so.per_face = true;
  Result<SaeResult> r = measureSae(m, img, enc, sig, so);
  ASSERT_TRUE(r.isOk());
  ASSERT_EQ(r->face_error.size(), 2u);
  ASSERT_EQ(r->face_samples.size(), 2u);
  EXPECT_EQ(r->face_samples[0] + r->face_samples[1], so.samples);
  EXPECT_NEAR(r->face_samples[1] / double(so.samples), 1.0 / 3, 0.005);
  EXPECT_NEAR(r->face_error[0] + r->face_error[1], r->rms * r->rms * 0.75, 1e-12);
  EXPECT_GT(r->face_error[0], 0.0);
  EXPECT_GT(r->face_error[1], 0.0);
  // Without per_face nothing is filled.
  EXPECT_TRUE(measureSae(m, img, enc, sig)->face_error.empty());
  // Truth constant 0 and a constant texture: error 0.1 everywhere, ∫ = 0.01 · area per face.
  AnalyticSignal const zero = fnSignal(m, 1, [](Vector3d const&, double* o) { o[0] = 0; });
  Image flat(8, 8, 1);
  for (double& v : flat.data) v = 0.55;  // decodes to 0.1
  Result<SaeResult> f = measureSae(m, flat, enc, zero, so);
  ASSERT_TRUE(f.isOk());
  EXPECT_NEAR(f->face_error[0], 0.01 * 0.75 * f->face_samples[0] / double(so.samples), 1e-12);
  EXPECT_NEAR(f->face_error[0] + f->face_error[1], 0.01 * 0.75, 1e-12);
}

// The breakdown on a kinked signal: g = |x - y| is linear on each triangle of the square and kinks
// along the shared diagonal, an interior edge. Bilinear reconstruction is exact for the linear parts
// (the extrapolated gutter is exact too), so all of the error lies in the bands within one texel of
// the interior edge, and none at two texels or more from it.
TEST(Sae, BreakdownPutsAKinkAlongAnInteriorEdgeInTheNearInteriorBands) {
  Mesh m = square();
  AnalyticSignal const kink = fnSignal(m, 1, [](Vector3d const& x, double* o) { o[0] = std::abs(x.x() - x.y()); });
  SignalEncoding enc{"attribute:_T", {-1}, {1}};
  TextureBakeOptions opt;
  opt.width = opt.height = 64;
  Image img = *bakeTexture(m, kink, enc, opt);
  SaeOptions so;
  so.samples = 100000;
  so.breakdown = true;
  Result<SaeResult> r = measureSae(m, img, enc, kink, so);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  ASSERT_EQ(r->bands.size(), 8u);
  double area = 0, share = 0, near_interior = 0;
  for (size_t b = 0; b < r->bands.size(); ++b) {
    SaeBand const& band = r->bands[b];
    EXPECT_EQ(band.border, b >= 4);
    area += band.area_fraction;
    share += band.error_share;
    if (!band.border && band.max_distance <= 1.0) near_interior += band.error_share;
    std::printf("%s [%g, %g): area %.3f share %.4f rms %.3g\n", band.border ? "border  " : "interior",
                band.min_distance, band.max_distance, band.area_fraction, band.error_share, band.rms);
  }
  EXPECT_NEAR(area, 1.0, 1e-12);
  EXPECT_NEAR(share, 1.0, 1e-12);
  // The error sits in a thin band (about 3 % of the area): the worst 1 % of the samples carry a
  // large share of it, and the shares grow with the fraction.
  ASSERT_EQ(r->worst_shares.size(), 3u);
  EXPECT_GT(r->worst_shares[0], 0.0);
  EXPECT_LT(r->worst_shares[0], r->worst_shares[1]);
  EXPECT_LT(r->worst_shares[1], r->worst_shares[2]);
  EXPECT_GT(r->worst_shares[2], 0.1);
  EXPECT_LE(r->worst_shares[2], 1.0);
  EXPECT_GT(r->rms, 1e-4);
  EXPECT_GT(near_interior, 0.9);
  SaeBand const& far_interior = r->bands[3];
  EXPECT_GT(far_interior.area_fraction, 0.2);  // most of the square is >= 2 texels from the diagonal
  EXPECT_LT(far_interior.rms, 1e-9);
  // Without breakdown, no bands and the same RMS.
  so.breakdown = false;
  Result<SaeResult> plain = measureSae(m, img, enc, kink, so);
  EXPECT_TRUE(plain->bands.empty());
  EXPECT_TRUE(plain->worst_shares.empty());
  EXPECT_EQ(plain->rms, r->rms);
  // Duplicated vertices with the same position and UV (as a glTF result has per primitive) do not
  // make the diagonal a border.
  Mesh split = m;
  split.V.conservativeResize(6, 3);
  split.UV.conservativeResize(6, 2);
  split.V.row(4) = m.V.row(0);
  split.V.row(5) = m.V.row(2);
  split.UV.row(4) = m.UV.row(0);
  split.UV.row(5) = m.UV.row(2);
  split.F.row(1) << 4, 5, 3;
  so.breakdown = true;
  Result<SaeResult> rd = measureSae(split, img, enc, kink, so);
  ASSERT_TRUE(rd.isOk());
  EXPECT_EQ(rd->rms, r->rms);
  for (size_t b = 0; b < r->bands.size(); ++b) EXPECT_EQ(rd->bands[b].error_share, r->bands[b].error_share);
  // A real UV seam along the diagonal (the upper triangle moved apart in UV, its own chart) turns it
  // into a chart border: the error now sits next to the border.
  Mesh seam = split;
  for (int v : {3, 4, 5}) seam.UV.row(v) += Eigen::RowVector2d(-0.05, 0.05);
  Image seam_img = *bakeTexture(seam, kink, enc, opt);
  Result<SaeResult> rs = measureSae(seam, seam_img, enc, kink, so);
  ASSERT_TRUE(rs.isOk());
  double near_border = 0;
  for (SaeBand const& band : rs->bands) {
    std::printf("seam %s [%g, %g): area %.3f share %.4f\n", band.border ? "border  " : "interior",
                band.min_distance, band.max_distance, band.area_fraction, band.error_share);
    if (band.border && band.max_distance <= 1.0) near_border += band.error_share;
  }
  EXPECT_GT(near_border, 0.9);
}

// Several textures (one atlas per material): each face is reconstructed from its own texture, so
// constant textures against a constant truth give each face's error exactly, and the RMS is theirs
// weighted by the faces' share of the sample points.
TEST(Sae, EachFaceReadsItsOwnTexture) {
  Mesh m = square(true);  // areas 1/2 and 1/4
  AnalyticSignal const truth = fnSignal(m, 1, [](Vector3d const&, double* o) { o[0] = 0.5; });
  SignalEncoding const enc{"attribute:_T", {0}, {1}};
  Image a(4, 4, 1), b(8, 8, 1);
  std::fill(a.data.begin(), a.data.end(), 0.5);  // exact on face 0
  std::fill(b.data.begin(), b.data.end(), 0.8);  // 0.3 off on face 1
  SaeOptions so{100000, 7};
  Result<SaeResult> r = measureSae(m, {&a, &b}, {0, 1}, enc, truth, so);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  int64_t on1 = 0;
  for (SurfacePoint const& p : samplePointsByArea(m, so.samples, so.seed)) on1 += p.face == 1;
  EXPECT_NEAR(r->rms, 0.3 * std::sqrt(double(on1) / double(so.samples)), 1e-12);
  EXPECT_NEAR(r->max, 0.3, 1e-12);
  // The same face texture for both is the single-texture measurement.
  Result<SaeResult> one = measureSae(m, {&a, &b}, {1, 1}, enc, truth, so);
  Result<SaeResult> single = measureSae(m, b, enc, truth, so);
  ASSERT_TRUE(one.isOk() && single.isOk());
  EXPECT_EQ(one->rms, single->rms);
  // The breakdown counts the edge between faces of different textures as a chart border: the two
  // faces' shared diagonal is interior with one texture, and a border with two.
  SaeOptions bo = so;
  bo.breakdown = true;
  auto interior = [](SaeResult const& x) {
    double sum = 0;
    for (SaeBand const& band : x.bands) sum += band.border ? 0 : band.area_fraction;
    return sum;
  };
  Result<SaeResult> shared = measureSae(m, {&a, &b}, {1, 1}, enc, truth, bo);
  Result<SaeResult> apart = measureSae(m, {&a, &b}, {0, 1}, enc, truth, bo);
  ASSERT_TRUE(shared.isOk() && apart.isOk());
  EXPECT_GT(interior(*shared), 0.2);
  EXPECT_EQ(interior(*apart), 0);
  // Indices that do not fit are refused.
  EXPECT_EQ(measureSae(m, {&a, &b}, {0}, enc, truth, so).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(measureSae(m, {&a, &b}, {0, 2}, enc, truth, so).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(measureSae(m, {}, {0, 0}, enc, truth, so).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace sigparam
