// libpng's error handling is longjmp-based: every libpng call of a read or write happens in the
// function that called setjmp, and every C++ object that must survive is declared before setjmp
// (and not modified between setjmp and a possible longjmp in a way the error path relies on).
#include "sigparam/image/png_io.h"

#include <png.h>

#include <csetjmp>
#include <cstring>
#include <functional>
#include <vector>

namespace sigparam {
namespace {

struct IoState {
  char const* data = nullptr;
  size_t size = 0;
  size_t pos = 0;
  std::string* out = nullptr;
  char message[256] = {0};
};

extern "C" void pngErrorFn(png_structp png, png_const_charp msg) {
  auto* st = static_cast<IoState*>(png_get_error_ptr(png));
  if (st != nullptr) std::snprintf(st->message, sizeof st->message, "%s", msg ? msg : "error");
  png_longjmp(png, 1);
}
extern "C" void pngWarningFn(png_structp, png_const_charp) {}

extern "C" void pngReadFn(png_structp png, png_bytep dst, png_size_t n) {
  auto* st = static_cast<IoState*>(png_get_io_ptr(png));
  if (n > st->size - st->pos) png_error(png, "truncated PNG data");
  std::memcpy(dst, st->data + st->pos, n);
  st->pos += n;
}

extern "C" void pngWriteFn(png_structp png, png_bytep src, png_size_t n) {
  auto* st = static_cast<IoState*>(png_get_io_ptr(png));
  st->out->append(reinterpret_cast<char const*>(src), n);
}
extern "C" void pngFlushFn(png_structp) {}

}  // namespace

Result<std::string> encodePng(Image const& img, int bits, std::function<bool(double)> const& tick) {
  if (bits != 8 && bits != 16) return invalidArgument("bits: must be 8 or 16");
  if (img.width <= 0 || img.height <= 0) return invalidArgument("image: empty");
  if (img.channels < 1 || img.channels > 4) {
    return invalidArgument("image: " + std::to_string(img.channels) + " channels (1..4 allowed)");
  }
  if (img.data.size() != size_t(img.width) * img.height * img.channels) {
    return invalidArgument("image: data size does not match width * height * channels");
  }
  if (img.width > 0x7fffff || img.height > 0x7fffff) return invalidArgument("image: too large");
  int const out_ch = img.channels == 4 ? 4 : 3;
  int const bytes_per = bits / 8;
  size_t const row_bytes = size_t(img.width) * out_ch * bytes_per;
  // One row at a time: the rows are quantized into `row` and written (the same bytes as writing the
  // whole image at once), with a chance to stop every 64 rows.
  std::vector<unsigned char> row(row_bytes);
  auto fillRow = [&](int j) {
    for (int i = 0; i < img.width; ++i) {
      for (int k = 0; k < out_ch; ++k) {
        int src_k = img.channels == 1 ? 0 : k;
        int q = src_k < img.channels ? quantizeChannel(img.at(i, j, src_k), bits) : 0;
        size_t o = (size_t(i) * out_ch + k) * bytes_per;
        if (bits == 8) {
          row[o] = static_cast<unsigned char>(q);
        } else {
          row[o] = static_cast<unsigned char>(q >> 8);
          row[o + 1] = static_cast<unsigned char>(q & 0xff);
        }
      }
    }
  };

  std::string out;
  IoState st;
  st.out = &out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &st, pngErrorFn, pngWarningFn);
  if (png == nullptr) return internalError("png: cannot create write struct");
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return internalError("png: cannot create info struct");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return internalError(std::string("png encode: ") + st.message);
  }
  png_set_write_fn(png, &st, pngWriteFn, pngFlushFn);
  png_set_compression_level(png, 6);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_ALL_FILTERS);
  png_set_IHDR(png, info, static_cast<png_uint_32>(img.width), static_cast<png_uint_32>(img.height),
               bits, out_ch == 4 ? PNG_COLOR_TYPE_RGB_ALPHA : PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int j = 0; j < img.height; ++j) {
    if ((j & 63) == 0 && tick && !tick(double(j) / img.height)) {
      png_destroy_write_struct(&png, &info);
      return cancelled("png encode: cancelled");
    }
    fillRow(j);
    png_write_row(png, row.data());
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

namespace {

struct Header {
  png_uint_32 w = 0, h = 0;
  int bit_depth = 0, color_type = 0;
};

}  // namespace

Result<Image> decodePng(std::string_view bytes, int64_t max_pixels,
                        std::function<bool(double)> const& tick) {
  if (bytes.size() < 8 || png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) != 0) {
    return invalidArgument("png: not a PNG file (bad signature)");
  }
  IoState st;
  st.data = bytes.data();
  st.size = bytes.size();
  std::vector<unsigned char> pixels;
  std::vector<png_bytep> rows;
  Image img;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &st, pngErrorFn, pngWarningFn);
  if (png == nullptr) return internalError("png: cannot create read struct");
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return internalError("png: cannot create info struct");
  }
  // Set before setjmp; read after a longjmp (volatile so the value is reliable).
  volatile int too_large = 0;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    if (too_large) return resourceExhausted(std::string("png: ") + st.message);
    return invalidArgument(std::string("png: corrupt data: ") + st.message);
  }
  png_set_read_fn(png, &st, pngReadFn);
  png_set_user_limits(png, 0x7fffffff, 0x7fffffff);
  png_set_chunk_malloc_max(png, 64u << 20);
  png_read_info(png, info);
  Header hd;
  hd.w = png_get_image_width(png, info);
  hd.h = png_get_image_height(png, info);
  hd.bit_depth = png_get_bit_depth(png, info);
  hd.color_type = png_get_color_type(png, info);
  if (hd.w == 0 || hd.h == 0) png_error(png, "zero size");
  if (int64_t(hd.w) * int64_t(hd.h) > max_pixels) {
    too_large = 1;
    png_error(png, "image larger than the pixel limit");
  }
  if (hd.color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (hd.color_type == PNG_COLOR_TYPE_GRAY && hd.bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (hd.color_type == PNG_COLOR_TYPE_GRAY || hd.color_type == PNG_COLOR_TYPE_GRAY_ALPHA) {
    png_set_gray_to_rgb(png);
  }
  int const passes = png_set_interlace_handling(png);  // 1 for a file that is not interlaced
  png_read_update_info(png, info);
  int const channels = png_get_channels(png, info);
  int const depth = png_get_bit_depth(png, info);
  size_t const row_bytes = png_get_rowbytes(png, info);
  if ((channels != 3 && channels != 4) || (depth != 8 && depth != 16) ||
      row_bytes != size_t(hd.w) * channels * (depth / 8)) {
    png_error(png, "unsupported pixel layout after expansion");
  }
  pixels.resize(row_bytes * hd.h);
  rows.resize(hd.h);
  for (png_uint_32 j = 0; j < hd.h; ++j) rows[j] = pixels.data() + row_bytes * j;
  // Row by row (every pass of an interlaced file), with a chance to stop every 64 rows.
  for (int pass = 0; pass < passes; ++pass) {
    for (png_uint_32 j = 0; j < hd.h; ++j) {
      if ((j & 63) == 0 && tick && !tick((pass + double(j) / hd.h) / passes)) {
        png_destroy_read_struct(&png, &info, nullptr);
        return cancelled("png decode: cancelled");
      }
      png_read_row(png, rows[j], nullptr);
    }
  }
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);

  img = Image(static_cast<int>(hd.w), static_cast<int>(hd.h), channels);
  double const m = depth == 8 ? 255.0 : 65535.0;
  size_t const n = size_t(hd.w) * hd.h * channels;
  for (size_t t = 0; t < n; ++t) {
    int q = depth == 8 ? pixels[t] : (int(pixels[2 * t]) << 8) | pixels[2 * t + 1];
    img.data[t] = q / m;
  }
  return img;
}

Result<int> pngBitDepth(std::string_view bytes) {
  if (bytes.size() < 33 ||
      png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) != 0) {
    return invalidArgument("png: not a PNG file (bad signature)");
  }
  // IHDR is the first chunk: length(4) "IHDR"(4) width(4) height(4) bit depth(1).
  if (std::memcmp(bytes.data() + 12, "IHDR", 4) != 0) return invalidArgument("png: IHDR missing");
  int d = static_cast<unsigned char>(bytes[24]);
  if (d == 16) return 16;
  if (d == 1 || d == 2 || d == 4 || d == 8) return 8;
  return invalidArgument("png: bad bit depth");
}

}  // namespace sigparam
