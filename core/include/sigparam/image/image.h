// A texture image of normalized channel values and the conversions of docs/FORMAT.md §3–§4:
// signal value <-> channel value c in [0,1] (SignalEncoding lo/hi), quantization to 8/16 bits, and
// bilinear clamp-to-edge reconstruction at (u, v).
#pragma once

#include <vector>

#include "sigparam/signal/signal.h"
#include "sigparam/util/status.h"

namespace sigparam {

// Row-major texture: data[(j * width + i) * channels + k] is channel k of texel (i, j), column i,
// row j. Row 0 is the first row stored in the PNG (v near 0, glTF convention). Values are
// normalized channel values c in [0, 1] (stored integer / 255 or / 65535 once quantized).
struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<double> data;  // width * height * channels

  Image() = default;
  Image(int w, int h, int c) : width(w), height(h), channels(c), data(size_t(w) * h * c, 0.0) {}
  double& at(int i, int j, int k) { return data[(size_t(j) * width + i) * channels + k]; }
  double at(int i, int j, int k) const { return data[(size_t(j) * width + i) * channels + k]; }
};

// Checks that enc has lo/hi for `channels` channels (one value each, or a single value for all),
// finite, hi != lo. INVALID_ARGUMENT naming the field otherwise.
Status validateEncoding(SignalEncoding const& enc, int channels);

// Channel k's lo / hi (a single-value encoding applies to every channel). Precondition: validated.
double encodingLo(SignalEncoding const& enc, int k);
double encodingHi(SignalEncoding const& enc, int k);

// The sRGB transfer function (IEC 61966-2-1) of a value in [0, 1]: linear -> encoded, and back.
double srgbEncode(double linear);
double srgbDecode(double encoded);

// docs/FORMAT.md §4: c = clamp((s - lo) / (hi - lo), 0, 1) of channel k (NaN -> 0), sRGB-encoded
// when enc.srgb. Not quantized.
double encodeChannel(double s, SignalEncoding const& enc, int k);
// docs/FORMAT.md §4: s = lo + c * (hi - lo) of channel k (c sRGB-decoded first when enc.srgb).
double decodeChannel(double c, SignalEncoding const& enc, int k);

// The stored integer of c at `bits` (8 or 16): round(clamp(c, 0, 1) * (2^bits - 1)).
int quantizeChannel(double c, int bits);
// Every value of img replaced by quantizeChannel(c, bits) / (2^bits - 1): what a PNG stores.
void quantizeImage(Image& img, int bits);

// docs/FORMAT.md §3 bilinear reconstruction at (u, v), clamp-to-edge: x = u*W - 0.5, y = v*H - 0.5, the
// four nearest texel centres, indices clamped. Writes img.channels values to out (normalized c).
// Non-finite u or v are treated as 0. Precondition: img is non-empty.
void bilinear(Image const& img, double u, double v, double* out);

}  // namespace sigparam
