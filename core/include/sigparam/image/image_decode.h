// The images a glTF material names (docs/FORMAT.md §5, textured sources): PNG (libpng, 8 or 16
// bits, exact) or JPEG (libjpeg-turbo, 8 bits), decoded to normalized channel values. Bytes from
// uploads: never trusted (tests/fuzz/fuzz_image.cpp).
#pragma once

#include <cstdint>
#include <string_view>

#include "sigparam/image/image.h"
#include "sigparam/util/status.h"

namespace sigparam {

// "image/png" or "image/jpeg" for bytes that start with that format's signature, else "".
std::string_view imageMimeType(std::string_view bytes);

// Decodes PNG or JPEG bytes (told apart by their signature) into an RGB or RGBA image (gray is
// expanded to RGB) of stored integer / (2^bits − 1) values, no colour conversion. INVALID_ARGUMENT
// for another format or corrupt data (the message names the format); RESOURCE_EXHAUSTED when
// width · height > max_pixels (checked before the pixels are decoded).
Result<Image> decodeTextureImage(std::string_view bytes, int64_t max_pixels = int64_t(8192) * 8192);

}  // namespace sigparam
