// Encoding writes the PNG itself (zlib for the compression, in parallel bands); decoding reads it with
// libpng. libpng's error handling is longjmp-based: every libpng call of a read happens in the
// function that called setjmp, and every C++ object that must survive is declared before setjmp
// (and not modified between setjmp and a possible longjmp in a way the error path relies on).
#include "sigparam/image/png_io.h"

#include <png.h>
#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <csetjmp>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <vector>

#include "sigparam/util/parallel.h"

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


}  // namespace

namespace {

// PNG's filters (ISO 15948 §9) of row `cur` against the row above (`prev`, zeros for the first),
// `bpp` bytes per pixel: out[0] the filter type, out[1..n] the filtered bytes; returns their sum of
// magnitudes read as signed bytes.
template <int Type>
uint64_t filterRow(unsigned char const* cur, unsigned char const* prev, size_t n, int bpp, unsigned char* out) {
  out[0] = static_cast<unsigned char>(Type);
  unsigned char* o = out + 1;
  uint64_t sum = 0;
  for (size_t i = 0; i < n; ++i) {
    int const a = i >= size_t(bpp) ? cur[i - bpp] : 0;
    int pred = 0;
    if constexpr (Type == 1) pred = a;
    if constexpr (Type == 2) pred = prev[i];
    if constexpr (Type == 3) pred = (a + prev[i]) >> 1;
    if constexpr (Type == 4) {
      int const b = prev[i], c = i >= size_t(bpp) ? prev[i - bpp] : 0;
      int const p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
      pred = pa <= pb && pa <= pc ? a : (pb <= pc ? b : c);
    }
    unsigned char const v = static_cast<unsigned char>(cur[i] - pred);
    o[i] = v;
    sum += static_cast<uint64_t>(std::abs(static_cast<int>(static_cast<signed char>(v))));
  }
  return sum;
}

// The filter of a row: the one whose bytes, read as signed, have the least sum of magnitudes (the
// heuristic of the PNG specification's §12.8 and of libpng); ties to the lower type.
void bestFilteredRow(unsigned char const* cur, unsigned char const* prev, size_t n, int bpp,
                     std::vector<unsigned char>& scratch, unsigned char* out) {
  scratch.resize(5 * (n + 1));
  uint64_t sums[5];
  sums[0] = filterRow<0>(cur, prev, n, bpp, &scratch[0]);
  sums[1] = filterRow<1>(cur, prev, n, bpp, &scratch[n + 1]);
  sums[2] = filterRow<2>(cur, prev, n, bpp, &scratch[2 * (n + 1)]);
  sums[3] = filterRow<3>(cur, prev, n, bpp, &scratch[3 * (n + 1)]);
  sums[4] = filterRow<4>(cur, prev, n, bpp, &scratch[4 * (n + 1)]);
  int best = 0;
  for (int t = 1; t < 5; ++t)
    if (sums[t] < sums[best]) best = t;
  std::memcpy(out, &scratch[size_t(best) * (n + 1)], n + 1);
}

void appendBigEndian(std::string& out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<char>((v >> s) & 0xff));
}

void appendChunk(std::string& out, char const* type, char const* data, size_t n) {
  appendBigEndian(out, static_cast<uint32_t>(n));
  size_t const start = out.size();
  out.append(type, 4);
  out.append(data, n);
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32(crc, reinterpret_cast<Bytef const*>(out.data() + start), static_cast<uInt>(4 + n));
  appendBigEndian(out, static_cast<uint32_t>(crc));
}

// Rows of filtered data per band (each band about 1 MiB): the bands are filtered and compressed at
// once, each as raw deflate primed with the 32 KiB before it (as pigz does), so that the stream
// differs from one deflate of the whole by a few bytes per band; their number depends on the image
// only, so the bytes do not depend on the threads.
constexpr size_t kBandBytes = size_t(1) << 20;
constexpr size_t kWindow = 32768;
// zlib's level: 5 rather than the default 6 measured a 17 % shorter bake stage for a file 4 %
// larger (fandisk-low at 1024: 0.321 -> 0.266 s, 424,618 -> 441,744 bytes; docs/BENCHMARKS.md
// "Pooled threads"); 3 or 1 grow it by 20 % or 36 %. The zlib header says "fast" (FLEVEL 1).
constexpr int kDeflateLevel = 5;

}  // namespace

Result<std::string> encodePng(Image const& img, int bits, std::function<bool(double)> const& tick, int threads) {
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
  int const bpp = out_ch * bytes_per;
  size_t const row_bytes = size_t(img.width) * bpp;
  size_t const stride = row_bytes + 1;  // a filtered row: its filter type, then its bytes
  int const H = img.height;
  // Row j quantized into `row` (16-bit big-endian, as PNG stores it).
  auto fillRow = [&](int j, unsigned char* row) {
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
  int const band_rows = static_cast<int>(std::max<size_t>(1, (kBandBytes + stride - 1) / stride));
  int const bands = (H + band_rows - 1) / band_rows;
  // The rows before a band whose filtered bytes prime its compressor (the last 32 KiB before it).
  int const dict_rows = static_cast<int>(std::min<size_t>(size_t(H), (kWindow + stride - 1) / stride));
  std::vector<std::string> deflated(static_cast<size_t>(bands));
  std::vector<uLong> adler(static_cast<size_t>(bands));
  std::vector<size_t> length(static_cast<size_t>(bands));
  std::atomic<bool> failed{false};
  // Each band on its own: its rows and the dictionary rows before it quantized and filtered (a
  // row's filter needs the row above it only), then deflated raw at kDeflateLevel with the
  // filtered-data strategy (libpng's), primed with those bytes; the last band ends the stream. Only the
  // compressed bands are kept, so the memory is a band per thread beside the output.
  auto band = [&](int64_t bi) {
    int const j0 = static_cast<int>(bi) * band_rows, j1 = std::min(H, j0 + band_rows);
    int const d0 = std::max(0, j0 - dict_rows);
    std::vector<unsigned char> rows(stride * size_t(j1 - d0));
    std::vector<unsigned char> prev(row_bytes, 0), cur(row_bytes), scratch;
    if (d0 > 0) fillRow(d0 - 1, prev.data());
    for (int j = d0; j < j1; ++j) {
      fillRow(j, cur.data());
      bestFilteredRow(cur.data(), prev.data(), row_bytes, bpp, scratch, &rows[stride * size_t(j - d0)]);
      std::swap(prev, cur);
    }
    size_t const begin = stride * size_t(j0 - d0), len = rows.size() - begin;
    z_stream z{};
    if (deflateInit2(&z, kDeflateLevel, Z_DEFLATED, -15, 8, Z_FILTERED) != Z_OK) {
      failed.store(true);
      return;
    }
    if (begin > 0) {
      size_t const d = std::min(kWindow, begin);
      deflateSetDictionary(&z, &rows[begin - d], static_cast<uInt>(d));
    }
    std::string& out = deflated[static_cast<size_t>(bi)];
    out.resize(deflateBound(&z, static_cast<uLong>(len)) + 16);
    z.next_in = &rows[begin];
    z.avail_in = static_cast<uInt>(len);
    z.next_out = reinterpret_cast<Bytef*>(out.data());
    z.avail_out = static_cast<uInt>(out.size());
    int const flush = bi + 1 == bands ? Z_FINISH : Z_SYNC_FLUSH;
    int const rc = deflate(&z, flush);
    if ((flush == Z_FINISH && rc != Z_STREAM_END) || (flush != Z_FINISH && rc != Z_OK) || z.avail_in != 0) failed.store(true);
    out.resize(out.size() - z.avail_out);
    deflateEnd(&z);
    adler[static_cast<size_t>(bi)] = adler32(adler32(0L, Z_NULL, 0), &rows[begin], static_cast<uInt>(len));
    length[static_cast<size_t>(bi)] = len;
  };
  if (tick && !tick(0)) return cancelled("png encode: cancelled");
  if (!parallelFor(bands, threads, band, [&tick](double f) { return !tick || tick(f); }))
    return cancelled("png encode: cancelled");
  if (failed.load()) return internalError("png encode: zlib failed");

  std::string out("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  appendBigEndian(ihdr, static_cast<uint32_t>(img.width));
  appendBigEndian(ihdr, static_cast<uint32_t>(H));
  ihdr.push_back(static_cast<char>(bits));
  ihdr.push_back(static_cast<char>(out_ch == 4 ? 6 : 2));  // colour type: RGBA, RGB
  ihdr.append(3, '\0');                                    // deflate, adaptive filters, no interlace
  appendChunk(out, "IHDR", ihdr.data(), ihdr.size());
  // The zlib stream, one IDAT per band: the header (deflate, 32 KiB window, a fast level) before
  // the first band, the Adler-32 of the whole after the last.
  uLong a = adler32(0L, Z_NULL, 0);
  for (int bi = 0; bi < bands; ++bi)
    a = adler32_combine(a, adler[static_cast<size_t>(bi)], static_cast<z_off_t>(length[static_cast<size_t>(bi)]));
  for (int bi = 0; bi < bands; ++bi) {
    std::string& part = deflated[static_cast<size_t>(bi)];
    if (bi == 0) part.insert(0, "\x78\x5e", 2);
    if (bi + 1 == bands) appendBigEndian(part, static_cast<uint32_t>(a));
    appendChunk(out, "IDAT", part.data(), part.size());
    std::string().swap(part);
  }
  appendChunk(out, "IEND", "", 0);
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
