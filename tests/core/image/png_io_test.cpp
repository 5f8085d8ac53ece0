#include "sigparam/image/png_io.h"

#include <gtest/gtest.h>
#include <png.h>
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <vector>

namespace sigparam {
namespace {

Image randomImage(int w, int h, int c, int bits, uint32_t seed) {
  std::mt19937 rng(seed);
  int const m = bits == 8 ? 255 : 65535;
  std::uniform_int_distribution<int> d(0, m);
  Image img(w, h, c);
  for (double& x : img.data) x = d(rng) / double(m);
  return img;
}

TEST(PngIo, RoundTripExactIntegers8And16Bit) {
  for (int bits : {8, 16}) {
    for (int c : {3, 4}) {
      Image img = randomImage(37, 23, c, bits, 7 + bits + c);
      img.data[0] = 0.0;
      img.data[1] = 1.0;
      Result<std::string> png = encodePng(img, bits);
      ASSERT_TRUE(png.isOk()) << png.status().toString();
      Result<Image> back = decodePng(*png);
      ASSERT_TRUE(back.isOk()) << back.status().toString();
      EXPECT_EQ(back->width, 37);
      EXPECT_EQ(back->height, 23);
      ASSERT_EQ(back->channels, c);
      EXPECT_EQ(back->data, img.data) << "bits " << bits << " channels " << c;  // bit-exact
      Result<int> depth = pngBitDepth(*png);
      ASSERT_TRUE(depth.isOk());
      EXPECT_EQ(*depth, bits);
    }
  }
}

// An image of several ~1 MiB bands (filtered and compressed at once): the same bytes on 1, 2 and 3
// threads, decoded bit-exactly by libpng (which checks every chunk's CRC and the stream's Adler-32),
// and within 1 % of the size of one deflate stream of the same filtered rows (same level and strategy).
TEST(PngIo, BandsCompressedAtOnceGiveTheSameBytesOnAnyThreads) {
  for (int bits : {8, 16}) {
    // A smooth gradient with noise in its low bits: filters and back-references both matter.
    int const w = 700, h = 650;
    Image img(w, h, 3);
    std::mt19937 rng(5);
    int const m = bits == 8 ? 255 : 65535;
    for (int j = 0; j < h; ++j)
      for (int i = 0; i < w; ++i)
        for (int k = 0; k < 3; ++k)
          img.at(i, j, k) = std::round(m * (0.5 + 0.4 * std::sin(0.01 * (i + 2 * j + 50 * k))) + int(rng() % 3)) / m;
    Result<std::string> one = encodePng(img, bits, {}, 1);
    ASSERT_TRUE(one.isOk()) << one.status().toString();
    for (int t : {2, 3}) EXPECT_EQ(*encodePng(img, bits, {}, t), *one) << bits << " bits, " << t << " threads";
    Result<Image> back = decodePng(*one);
    ASSERT_TRUE(back.isOk()) << back.status().toString();
    EXPECT_EQ(back->data, img.data) << bits << " bits";
    // The filtered rows again (the IDAT payload inflated), deflated as one stream at the encoder's
    // level (5).
    std::string idat;
    for (size_t at = 8; at + 8 <= one->size();) {
      uint32_t const len = (uint32_t(uint8_t((*one)[at])) << 24) | (uint32_t(uint8_t((*one)[at + 1])) << 16) |
                           (uint32_t(uint8_t((*one)[at + 2])) << 8) | uint32_t(uint8_t((*one)[at + 3]));
      if (one->compare(at + 4, 4, "IDAT") == 0) idat.append(*one, at + 8, len);
      at += 12 + len;
    }
    std::vector<unsigned char> raw(size_t(h) * (1 + size_t(w) * 3 * (bits / 8)));
    uLongf raw_len = raw.size();
    ASSERT_EQ(uncompress(raw.data(), &raw_len, reinterpret_cast<Bytef const*>(idat.data()), idat.size()), Z_OK);
    ASSERT_EQ(raw_len, raw.size());
    z_stream z{};
    ASSERT_EQ(deflateInit2(&z, 5, Z_DEFLATED, 15, 8, Z_FILTERED), Z_OK);
    std::vector<unsigned char> single(deflateBound(&z, raw_len));
    z.next_in = raw.data();
    z.avail_in = static_cast<uInt>(raw_len);
    z.next_out = single.data();
    z.avail_out = static_cast<uInt>(single.size());
    ASSERT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
    unsigned long const single_len = z.total_out;
    deflateEnd(&z);
    EXPECT_GT(idat.size(), 1024u * 1024u / 50) << "too small for several bands to matter";
    EXPECT_LT(double(idat.size()), 1.01 * double(single_len)) << bits << " bits";
    std::printf("%d bits: %zu bytes in bands, %lu as one stream\n", bits, idat.size(), single_len);
    // Rows of every filter type: the choice per row is made.
    std::set<int> types;
    size_t const stride = 1 + size_t(w) * 3 * (bits / 8);
    for (int j = 0; j < h; ++j) types.insert(raw[size_t(j) * stride]);
    EXPECT_GE(types.size(), 2u);
  }
}

TEST(PngIo, ScalarIsWrittenToRgbAndEncodingIsDeterministic) {
  Image img = randomImage(8, 5, 1, 16, 3);
  Result<std::string> a = encodePng(img, 16);
  Result<std::string> b = encodePng(img, 16);
  ASSERT_TRUE(a.isOk() && b.isOk());
  EXPECT_EQ(*a, *b);
  EXPECT_EQ(a->find("tIME"), std::string::npos);
  Result<Image> back = decodePng(*a);
  ASSERT_TRUE(back.isOk());
  ASSERT_EQ(back->channels, 3);
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 8; ++i)
      for (int k = 0; k < 3; ++k) EXPECT_EQ(back->at(i, j, k), img.at(i, j, 0));
}

TEST(PngIo, UnquantizedValuesAreRoundedAndClamped) {
  Image img(2, 1, 3);
  img.data = {0.5, 1.7, -0.2, 0.1, 0.2, 0.3};
  Result<std::string> png = encodePng(img, 8);
  ASSERT_TRUE(png.isOk());
  Result<Image> back = decodePng(*png);
  ASSERT_TRUE(back.isOk());
  EXPECT_DOUBLE_EQ(back->data[0], 128 / 255.0);
  EXPECT_DOUBLE_EQ(back->data[1], 1.0);
  EXPECT_DOUBLE_EQ(back->data[2], 0.0);
  EXPECT_DOUBLE_EQ(back->data[3], 26 / 255.0);  // round(25.5)
}

// Writes a gray (or gray + alpha) PNG with libpng directly.
std::string grayPng(int w, int h, int bits, bool alpha) {
  std::string out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_set_write_fn(
      png, &out,
      [](png_structp p, png_bytep d, png_size_t n) {
        static_cast<std::string*>(png_get_io_ptr(p))->append(reinterpret_cast<char*>(d), n);
      },
      nullptr);
  png_set_IHDR(png, info, w, h, bits, alpha ? PNG_COLOR_TYPE_GRAY_ALPHA : PNG_COLOR_TYPE_GRAY,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  int const ch = alpha ? 2 : 1, bpc = bits / 8;
  std::vector<unsigned char> row(size_t(w) * ch * bpc);
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i)
      for (int k = 0; k < ch; ++k)
        for (int b = 0; b < bpc; ++b)
          row[(size_t(i) * ch + k) * bpc + b] = (i * 16 + j + k * 7 + b) & 0xff;
    png_write_row(png, row.data());
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

TEST(PngIo, GrayIsReadAsRgbAndGrayAlphaAsRgba) {
  Result<Image> g = decodePng(grayPng(4, 3, 8, false));
  ASSERT_TRUE(g.isOk()) << g.status().toString();
  ASSERT_EQ(g->channels, 3);
  EXPECT_DOUBLE_EQ(g->at(2, 1, 0), (2 * 16 + 1) / 255.0);
  EXPECT_DOUBLE_EQ(g->at(2, 1, 2), (2 * 16 + 1) / 255.0);
  Result<Image> ga = decodePng(grayPng(4, 3, 16, true));
  ASSERT_TRUE(ga.isOk()) << ga.status().toString();
  ASSERT_EQ(ga->channels, 4);
  int const hi = (1 * 16 + 2 + 7) & 0xff, lo = (1 * 16 + 2 + 7 + 1) & 0xff;  // alpha of texel (1,2)
  EXPECT_DOUBLE_EQ(ga->at(1, 2, 3), (hi * 256 + lo) / 65535.0);
}

TEST(PngIo, CorruptInputIsRejectedWithoutCrashing) {
  Image img = randomImage(64, 64, 3, 8, 11);
  std::string png = *encodePng(img, 8);
  EXPECT_EQ(decodePng("").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(decodePng("not a png at all").status().code(), StatusCode::kInvalidArgument);
  // Truncations at many lengths.
  for (size_t len :
       {size_t(8), size_t(20), size_t(33), size_t(60), png.size() / 2, png.size() - 13}) {
    Result<Image> r = decodePng(std::string_view(png).substr(0, len));
    EXPECT_FALSE(r.isOk()) << "len " << len;
    if (!r.isOk()) EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  }
  // Flipped bytes inside the compressed data (CRC or zlib errors).
  for (size_t pos : {size_t(16), size_t(45), png.size() / 2, png.size() - 20}) {
    std::string bad = png;
    bad[pos] = char(bad[pos] ^ 0x5a);
    Result<Image> r = decodePng(bad);
    EXPECT_FALSE(r.isOk()) << "pos " << pos;
  }
  // Header claiming a huge image.
  EXPECT_EQ(decodePng(png, 100).status().code(), StatusCode::kResourceExhausted);
  EXPECT_FALSE(encodePng(img, 12).isOk());
  Image five(2, 2, 5);
  EXPECT_FALSE(encodePng(five, 8).isOk());
}

// Many random mutations of valid files (8 and 16 bit, RGB and RGBA): decoding either succeeds
// with a consistent image or fails with INVALID_ARGUMENT; never a crash (run under ASan/UBSan too).
TEST(PngIo, RandomMutationsNeverCrash) {
  std::mt19937 rng(99);
  int ok = 0, rejected = 0;
  for (int bits : {8, 16}) {
    for (int c : {3, 4}) {
      std::string const png = *encodePng(randomImage(19, 11, c, bits, 5), bits);
      for (int trial = 0; trial < 300; ++trial) {
        std::string bad = png;
        int const edits = 1 + int(rng() % 4);
        for (int e = 0; e < edits; ++e) bad[rng() % bad.size()] = char(rng() & 0xff);
        if (trial % 3 == 0) bad.resize(rng() % bad.size());
        Result<Image> r = decodePng(bad);
        if (r.isOk()) {
          ++ok;
          EXPECT_EQ(r->data.size(), size_t(r->width) * r->height * r->channels);
        } else {
          ++rejected;
          EXPECT_TRUE(r.status().code() == StatusCode::kInvalidArgument ||
                      r.status().code() == StatusCode::kResourceExhausted);
        }
      }
    }
  }
  EXPECT_GT(rejected, 900);
}

}  // namespace
}  // namespace sigparam
