#include "sigparam/image/image.h"

#include <gtest/gtest.h>

namespace sigparam {
namespace {

TEST(Image, EncodeDecodeChannelPerFormat4) {
  SignalEncoding enc{"normal", {-1, -1, -1}, {1, 1, 1}};
  EXPECT_DOUBLE_EQ(encodeChannel(0.0, enc, 1), 0.5);
  EXPECT_DOUBLE_EQ(encodeChannel(-3.0, enc, 0), 0.0);  // clamped
  EXPECT_DOUBLE_EQ(encodeChannel(2.0, enc, 2), 1.0);   // clamped
  EXPECT_DOUBLE_EQ(encodeChannel(std::nan(""), enc, 2), 0.0);
  EXPECT_DOUBLE_EQ(decodeChannel(0.75, enc, 0), 0.5);
  SignalEncoding single{"attribute:_S", {2}, {4}};  // a single lo/hi for all channels
  EXPECT_TRUE(validateEncoding(single, 3).isOk());
  EXPECT_DOUBLE_EQ(encodeChannel(3.0, single, 2), 0.5);
  EXPECT_FALSE(validateEncoding(enc, 4).isOk());
  SignalEncoding bad{"color", {0, 0, 0}, {1, 0, 1}};
  EXPECT_FALSE(validateEncoding(bad, 3).isOk());
}

// "transfer": "srgb" (docs/FORMAT.md §4): the sRGB curve's reference values, and decode ∘ encode
// the identity on both pieces of the curve.
TEST(Image, SrgbEncodingFollowsTheSrgbCurve) {
  SignalEncoding enc{"color", {0, 0, 0}, {1, 1, 1}, true};
  EXPECT_DOUBLE_EQ(encodeChannel(0.0, enc, 0), 0.0);
  EXPECT_DOUBLE_EQ(encodeChannel(1.0, enc, 0), 1.0);
  EXPECT_NEAR(encodeChannel(0.002, enc, 1), 12.92 * 0.002, 1e-15);
  EXPECT_NEAR(encodeChannel(0.5, enc, 2), 0.735356983, 1e-9);    // linear 0.5 is sRGB 188/255
  EXPECT_NEAR(encodeChannel(0.214041, enc, 0), 0.5, 1e-6);        // and sRGB 0.5 is linear 0.214
  EXPECT_DOUBLE_EQ(encodeChannel(1.5, enc, 0), 1.0);  // clamped before the curve
  for (double s : {0.0, 0.001, 0.0031308, 0.01, 0.2, 0.5, 0.9, 1.0})
    EXPECT_NEAR(decodeChannel(encodeChannel(s, enc, 0), enc, 0), s, 1e-12) << s;
  SignalEncoding linear = enc;
  linear.srgb = false;
  EXPECT_DOUBLE_EQ(encodeChannel(0.5, linear, 0), 0.5);
}

TEST(Image, QuantizeRoundsAndClamps) {
  EXPECT_EQ(quantizeChannel(0.5, 8), 128);  // round(127.5) = 128
  EXPECT_EQ(quantizeChannel(0.5, 16), 32768);
  EXPECT_EQ(quantizeChannel(1.0 / 255 * 3.49, 8), 3);
  EXPECT_EQ(quantizeChannel(-0.1, 8), 0);
  EXPECT_EQ(quantizeChannel(1.2, 16), 65535);
  Image img(1, 1, 1);
  img.data[0] = 0.3;
  quantizeImage(img, 8);
  EXPECT_DOUBLE_EQ(img.data[0], 77.0 / 255);  // round(76.5) = 77
}

// A 3 x 2 texture with hand-computed reconstructions (docs/FORMAT.md §3).
TEST(Image, BilinearMatchesHandComputedIncludingClampToEdge) {
  Image img(3, 2, 1);
  // Row 0: 0 1 2, row 1: 10 11 12.
  double vals[] = {0, 1, 2, 10, 11, 12};
  for (int t = 0; t < 6; ++t) img.data[t] = vals[t];
  double out;
  // Texel centre (1, 0): u = 1.5/3, v = 0.5/2.
  bilinear(img, 1.5 / 3, 0.25, &out);
  EXPECT_NEAR(out, 1.0, 1e-12);
  // u = 0.6 -> x = 1.3, v = 0.5 -> y = 0.5: (1-.5)*(.7*1+.3*2) + .5*(.7*11+.3*12) = 0.65 + 5.65
  bilinear(img, 0.6, 0.5, &out);
  EXPECT_NEAR(out, 6.3, 1e-12);
  // Clamp-to-edge: u = 0.05 -> x = -0.35, i0 = -1 -> clamped to 0 for both; v = 0.9 -> y = 1.3,
  // j0 = 1, j0+1 = 2 -> clamped to 1: the value is T(0, 1) = 10.
  bilinear(img, 0.05, 0.9, &out);
  EXPECT_NEAR(out, 10.0, 1e-12);
  // Corner (1, 0): x = 2.5 -> i0 = 2 (fx = .5, both clamped to 2); y = -0.5 -> j0 = -1 (fy = .5,
  // rows -1 -> 0 and 0): value T(2, 0) = 2.
  bilinear(img, 1.0, 0.0, &out);
  EXPECT_NEAR(out, 2.0, 1e-12);
  // Between rows on the left edge: u = 0 -> column 0 only; v = 0.5 -> y = .5: (0 + 10) / 2.
  bilinear(img, 0.0, 0.5, &out);
  EXPECT_NEAR(out, 5.0, 1e-12);
  // Far outside and non-finite inputs do not crash.
  bilinear(img, 1e300, -1e300, &out);
  EXPECT_NEAR(out, 2.0, 1e-12);
  bilinear(img, std::nan(""), 0.25, &out);
  EXPECT_NEAR(out, 0.0, 1e-12);
}

}  // namespace
}  // namespace sigparam
