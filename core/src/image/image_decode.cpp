// imageMimeType and decodeTextureImage (image/image_decode.h): PNG through png_io, JPEG through stb_image.
#include "sigparam/image/image_decode.h"

#include <stb/stb_image.h>

#include <string>

#include "sigparam/image/png_io.h"

namespace sigparam {

std::string_view imageMimeType(std::string_view bytes) {
  auto starts = [&](std::string_view magic) { return bytes.substr(0, magic.size()) == magic; };
  if (starts("\x89PNG\r\n\x1a\n")) return "image/png";
  if (starts("\xff\xd8\xff")) return "image/jpeg";
  return "";
}

Result<Image> decodeTextureImage(std::string_view bytes, int64_t max_pixels) {
  std::string_view const mime = imageMimeType(bytes);
  if (mime == "image/png") return decodePng(bytes, max_pixels);
  if (mime != "image/jpeg") return invalidArgument("image: neither PNG nor JPEG (by its first bytes)");
  if (bytes.size() > size_t(1) << 30) return resourceExhausted("image: JPEG larger than 1 GiB");
  auto const* data = reinterpret_cast<stbi_uc const*>(bytes.data());
  int const n = static_cast<int>(bytes.size());
  int w = 0, h = 0, comp = 0;
  if (!stbi_info_from_memory(data, n, &w, &h, &comp) || w <= 0 || h <= 0)
    return invalidArgument(std::string("image: JPEG header not readable (") + stbi_failure_reason() + ")");
  if (int64_t(w) * h > max_pixels)
    return resourceExhausted("image: JPEG of " + std::to_string(w) + "x" + std::to_string(h) + " pixels exceeds the limit");
  stbi_uc* pixels = stbi_load_from_memory(data, n, &w, &h, &comp, 3);
  if (!pixels) return invalidArgument(std::string("image: JPEG not decodable (") + stbi_failure_reason() + ")");
  Image img(w, h, 3);
  for (size_t i = 0; i < img.data.size(); ++i) img.data[i] = pixels[i] / 255.0;
  stbi_image_free(pixels);
  return img;
}

}  // namespace sigparam
