#include "sigparam/image/image.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace sigparam {

Status validateEncoding(SignalEncoding const& enc, int channels) {
  auto checkSize = [&](std::vector<double> const& v, char const* name) -> Status {
    if (v.size() != 1 && static_cast<int>(v.size()) != channels) {
      return invalidArgument(std::string("encoding.") + name + ": " + std::to_string(v.size()) +
                             " values for a signal of " + std::to_string(channels) + " channels");
    }
    for (double x : v) {
      if (!std::isfinite(x))
        return invalidArgument(std::string("encoding.") + name + ": not finite");
    }
    return Status::ok();
  };
  if (channels < 1) return invalidArgument("signal: no channels");
  if (Status s = checkSize(enc.lo, "lo"); !s) return s;
  if (Status s = checkSize(enc.hi, "hi"); !s) return s;
  for (int k = 0; k < channels; ++k) {
    if (encodingLo(enc, k) == encodingHi(enc, k)) {
      return invalidArgument("encoding: hi == lo in channel " + std::to_string(k));
    }
  }
  return Status::ok();
}

double encodingLo(SignalEncoding const& enc, int k) {
  return enc.lo.size() == 1 ? enc.lo[0] : enc.lo[static_cast<size_t>(k)];
}
double encodingHi(SignalEncoding const& enc, int k) {
  return enc.hi.size() == 1 ? enc.hi[0] : enc.hi[static_cast<size_t>(k)];
}

double srgbEncode(double c) { return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1 / 2.4) - 0.055; }

double srgbDecode(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

double encodeChannel(double s, SignalEncoding const& enc, int k) {
  double const lo = encodingLo(enc, k), hi = encodingHi(enc, k);
  double c = (s - lo) / (hi - lo);
  if (!(c > 0)) return 0.0;  // also NaN
  c = c < 1 ? c : 1.0;
  return enc.srgb ? srgbEncode(c) : c;
}

double decodeChannel(double c, SignalEncoding const& enc, int k) {
  double const lo = encodingLo(enc, k), hi = encodingHi(enc, k);
  if (enc.srgb) c = srgbDecode(c);
  return lo + c * (hi - lo);
}

int quantizeChannel(double c, int bits) {
  assert(bits == 8 || bits == 16);
  double const m = bits == 8 ? 255.0 : 65535.0;
  if (!(c > 0)) return 0;
  if (c >= 1) return static_cast<int>(m);
  return static_cast<int>(std::lround(c * m));
}

void quantizeImage(Image& img, int bits) {
  double const m = bits == 8 ? 255.0 : 65535.0;
  for (double& c : img.data) c = quantizeChannel(c, bits) / m;
}

void bilinear(Image const& img, double u, double v, double* out) {
  assert(img.width > 0 && img.height > 0 && img.channels > 0);
  if (!std::isfinite(u)) u = 0;
  if (!std::isfinite(v)) v = 0;
  // Keep the floor within int range; anything beyond the texture clamps to the edge anyway.
  double const x = std::clamp(u * img.width - 0.5, -2.0, img.width + 1.0);
  double const y = std::clamp(v * img.height - 0.5, -2.0, img.height + 1.0);
  double const xf = std::floor(x), yf = std::floor(y);
  double const fx = x - xf, fy = y - yf;
  int const i0 = static_cast<int>(xf), j0 = static_cast<int>(yf);
  int const ia = std::clamp(i0, 0, img.width - 1), ib = std::clamp(i0 + 1, 0, img.width - 1);
  int const ja = std::clamp(j0, 0, img.height - 1), jb = std::clamp(j0 + 1, 0, img.height - 1);
  int const c = img.channels;
  double const* t00 = &img.data[(size_t(ja) * img.width + ia) * c];
  double const* t10 = &img.data[(size_t(ja) * img.width + ib) * c];
  double const* t01 = &img.data[(size_t(jb) * img.width + ia) * c];
  double const* t11 = &img.data[(size_t(jb) * img.width + ib) * c];
  for (int k = 0; k < c; ++k) {
    out[k] = (1 - fy) * ((1 - fx) * t00[k] + fx * t10[k]) + fy * ((1 - fx) * t01[k] + fx * t11[k]);
  }
}

}  // namespace sigparam
