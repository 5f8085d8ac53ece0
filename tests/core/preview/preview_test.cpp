// preview/preview.h: the rasterizer's coverage, depth order and shadings on analytic scenes, its
// determinism across threads, and its errors.
#include <gtest/gtest.h>

#include <cmath>

#include "sigparam/preview/preview.h"

namespace sigparam {
namespace {

// A square [-1, 1]² in the plane z = depth, facing +z, as two triangles.
Mesh square(double depth, double half = 1.0) {
  Mesh m;
  m.V.resize(4, 3);
  m.V << -half, -half, depth, half, -half, depth, half, half, depth, -half, half, depth;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 2, 3;
  return m;
}

PreviewSurface constant(Mesh const& m, Eigen::Vector3d v, int channels = 3) {
  return {&m, [v](int, Eigen::Vector3d const&, double* out) { for (int k = 0; k < 3; ++k) out[k] = v[k]; }, channels};
}

// The grey of kNormal for normal n seen in the front view (previewViews()[0]: towards +z, up +y).
double frontGrey(Eigen::Vector3d const& n) {
  Eigen::Vector3d const light = Eigen::Vector3d(-0.45, 0.55, 0.70).normalized();
  double const i = 0.05 + 0.75 * std::max(0.0, n.dot(light)) + 0.20 * std::max(0.0, n.z());
  return srgbEncode(0.7 * i);
}

TEST(Preview, LayoutIsThreeViewsByTwoRowsAndTheFrontViewShadesTheNormal) {
  Mesh const m = square(0);
  PreviewOptions o;
  o.view_size = 64;
  auto img = renderPreview(constant(m, {0, 0, 1}), constant(m, {0, 0, -1}), PreviewShading::kNormal, o);
  ASSERT_TRUE(img.isOk()) << img.status().toString();
  EXPECT_EQ(img->width, 3 * 64);
  EXPECT_EQ(img->height, 2 * 64);
  EXPECT_EQ(img->channels, 3);
  // The centre of the front view, top row: the normal facing the viewer.
  EXPECT_NEAR(img->at(32, 32, 0), frontGrey({0, 0, 1}), 1e-12);
  // Bottom row: a normal facing away gets the ambient only.
  EXPECT_NEAR(img->at(32, 64 + 32, 0), srgbEncode(0.7 * 0.05), 1e-12);
  // A corner of the view is background.
  EXPECT_NEAR(img->at(0, 0, 1), 0.18, 1e-12);
}

TEST(Preview, TheNearerSurfaceHidesTheFartherWhateverTheFaceOrder) {
  // Two squares one behind the other in one mesh, a value per face: the front one (z = 0.5) must
  // show at the centre of the front view, listed first or last.
  for (bool front_first : {true, false}) {
    Mesh const a = square(front_first ? 0.5 : -0.5), b = square(front_first ? -0.5 : 0.5, 0.5);
    Mesh m;
    m.V.resize(8, 3);
    m.V << a.V, b.V;
    m.F.resize(4, 3);
    m.F << a.F, b.F.array() + 4;
    double const front_value = 0.9, back_value = 0.1;
    PreviewSurface s{&m, [&](int f, Eigen::Vector3d const&, double* out) {
                       bool const first = f < 2;
                       out[0] = first == front_first ? front_value : back_value;
                     }, 1};
    PreviewOptions o;
    o.view_size = 32;
    auto img = renderPreview(s, s, PreviewShading::kValue, o);
    ASSERT_TRUE(img.isOk());
    EXPECT_DOUBLE_EQ(img->at(16, 16, 0), front_value) << front_first;
    EXPECT_DOUBLE_EQ(img->at(16, 32 + 16, 2), front_value) << front_first;
  }
}

TEST(Preview, ValueShadingIsUnlitAndColourShadingIsLitBySRgbRules) {
  Mesh const m = square(0);
  PreviewOptions o;
  o.view_size = 32;
  auto value = renderPreview(constant(m, {0.25, 0.5, 0.75}), constant(m, {0.4, 0, 0}, 1), PreviewShading::kValue, o);
  ASSERT_TRUE(value.isOk());
  EXPECT_DOUBLE_EQ(value->at(16, 16, 0), 0.25);
  EXPECT_DOUBLE_EQ(value->at(16, 16, 2), 0.75);
  EXPECT_DOUBLE_EQ(value->at(16, 48, 1), 0.4);  // one channel: grey
  auto colour = renderPreview(constant(m, {0.5, 0.2, 0.1}), constant(m, {0.5, 0.2, 0.1}), PreviewShading::kColor, o);
  ASSERT_TRUE(colour.isOk());
  // Facing the viewer: lit by 0.55 + 0.45 = 1, so the linear colour itself, sRGB-encoded.
  EXPECT_NEAR(colour->at(16, 16, 0), srgbEncode(0.5), 1e-12);
  EXPECT_NEAR(colour->at(16, 16, 1), srgbEncode(0.2), 1e-12);
}

TEST(Preview, TheImageDoesNotDependOnTheThreads) {
  Mesh const m = square(0);
  PreviewSurface s{&m, [](int f, Eigen::Vector3d const& b, double* out) {
                     out[0] = b[0] - 0.5; out[1] = b[1] * 0.3; out[2] = 1 - 0.1 * f;
                   }, 3};
  PreviewOptions o;
  o.view_size = 48;
  o.threads = 1;
  auto one = renderPreview(s, s, PreviewShading::kNormal, o);
  o.threads = 2;
  auto two = renderPreview(s, s, PreviewShading::kNormal, o);
  ASSERT_TRUE(one.isOk() && two.isOk());
  EXPECT_EQ(one->data, two->data);
}

TEST(Preview, BadInputsAreRefusedAndACancelStops) {
  Mesh const m = square(0);
  Mesh const empty;
  PreviewOptions o;
  o.view_size = 8;
  EXPECT_EQ(renderPreview(constant(m, {0, 0, 1}), constant(m, {0, 0, 1}), PreviewShading::kNormal, o).status().code(),
            StatusCode::kInvalidArgument);
  o.view_size = 32;
  EXPECT_EQ(renderPreview(constant(empty, {0, 0, 1}), constant(m, {0, 0, 1}), PreviewShading::kNormal, o).status().code(),
            StatusCode::kInvalidArgument);
  o.tick = [](double) { return false; };
  EXPECT_EQ(renderPreview(constant(m, {0, 0, 1}), constant(m, {0, 0, 1}), PreviewShading::kNormal, o).status().code(),
            StatusCode::kCancelled);
}

}  // namespace
}  // namespace sigparam
