// libFuzzer target: decodeTextureImage (core/src/image/image_decode.cpp), the decoder of the PNG and
// JPEG images a textured source's material names (libpng and libjpeg-turbo underneath), on arbitrary
// bytes. Any crash, leak or sanitizer report is a bug, and so is a decoded image whose size does not
// match its pixels or that lies outside [0, 1].
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "sigparam/image/image_decode.h"

extern "C" int LLVMFuzzerTestOneInput(uint8_t const* data, size_t size) {
  auto img = sigparam::decodeTextureImage(std::string_view(reinterpret_cast<char const*>(data), size), 1 << 20);
  if (!img) {
    if (img.status().message().empty()) std::abort();
    return 0;
  }
  if (img->width <= 0 || img->height <= 0 || (img->channels != 3 && img->channels != 4)) std::abort();
  if (img->data.size() != size_t(img->width) * size_t(img->height) * size_t(img->channels)) std::abort();
  for (double v : img->data)
    if (!(v >= 0 && v <= 1)) std::abort();
  return 0;
}
