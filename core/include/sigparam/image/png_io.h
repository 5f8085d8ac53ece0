// PNG encoding (zlib) and decoding (libpng) of an Image (docs/FORMAT.md §2 "Texture", §4).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "sigparam/image/image.h"
#include "sigparam/util/status.h"

namespace sigparam {

// Encodes img as a PNG of `bits` (8 or 16) per channel. Channels: 1 -> RGB with the value in R, G
// and B; 2 -> RGB with B = 0; 3 -> RGB; 4 -> RGBA. Values are quantized as quantizeChannel (round,
// clamp). Deterministic bytes whatever the threads: each row's filter the one of least sum of
// magnitudes, zlib level 5 (Z_FILTERED) over bands of about 1 MiB compressed at once (each primed with the 32 KiB
// before it), no time or text chunks, no gamma. INVALID_ARGUMENT for bits other than 8/16, 0 or > 4
// channels, an empty image or a data size mismatch. tick(fraction done) is called as bands finish;
// CANCELLED when it returns false. threads: as parallelFor's (0 = all cores).
Result<std::string> encodePng(Image const& img, int bits, std::function<bool(double)> const& tick = {},
                              int threads = 1);

// Decodes PNG bytes: 8 or 16 bits (1/2/4-bit gray and palettes expanded to 8), gray -> RGB, gray +
// alpha -> RGBA, palette -> RGB, RGB, RGBA. Values are the stored integers / 255 or / 65535 (no
// gamma conversion). INVALID_ARGUMENT for corrupt or truncated data (never a crash);
// RESOURCE_EXHAUSTED when width * height > max_pixels. tick(fraction of rows read) every 64 rows;
// CANCELLED when it returns false.
Result<Image> decodePng(std::string_view bytes, int64_t max_pixels = int64_t(8192) * 8192,
                        std::function<bool(double)> const& tick = {});

// Bits per channel of the stored PNG (8 or 16; 1/2/4-bit files report 8) or an error.
Result<int> pngBitDepth(std::string_view bytes);

}  // namespace sigparam
