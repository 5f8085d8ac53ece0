// imageMimeType and decodeTextureImage (image/image_decode.h): PNG through png_io, JPEG through
// libjpeg(-turbo), whose errors return here (error_exit longjmps back) instead of ending the process:
// stb_image's JPEG decoder asserts on some malformed Huffman data (found by fuzz_image, 2026-12-24).
#include "sigparam/image/image_decode.h"

#include <csetjmp>
#include <cstdio>
#include <string>
#include <vector>

#include <jpeglib.h>

#include "sigparam/image/png_io.h"

namespace sigparam {
namespace {

struct JpegErrors {
  jpeg_error_mgr mgr;  // first: libjpeg hands back a pointer to it
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

[[noreturn]] void jpegErrorExit(j_common_ptr cinfo) {
  auto* errors = reinterpret_cast<JpegErrors*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, errors->message);
  std::longjmp(errors->jump, 1);
}

void jpegNoMessage(j_common_ptr) {}  // warnings (corrupt data it can recover from) stay quiet

enum class JpegOutcome { kDecoded, kFailed, kTooLarge };

// Decodes to 8-bit RGB rows in *rgb (width × height × 3). Only plain C state lives in this frame
// across setjmp; *rgb is reached through a pointer.
JpegOutcome decodeJpegRgb(unsigned char const* data, unsigned long size, int64_t max_pixels,
                          std::vector<unsigned char>* rgb, int* width, int* height, JpegErrors* errors) {
  jpeg_decompress_struct cinfo;
  cinfo.err = jpeg_std_error(&errors->mgr);
  errors->mgr.error_exit = jpegErrorExit;
  errors->mgr.output_message = jpegNoMessage;
  errors->message[0] = '\0';
  if (setjmp(errors->jump)) {
    jpeg_destroy_decompress(&cinfo);
    return JpegOutcome::kFailed;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, data, size);
  jpeg_read_header(&cinfo, TRUE);
  *width = static_cast<int>(cinfo.image_width);
  *height = static_cast<int>(cinfo.image_height);
  if (int64_t(cinfo.image_width) * cinfo.image_height > max_pixels) {
    jpeg_destroy_decompress(&cinfo);
    return JpegOutcome::kTooLarge;
  }
  cinfo.out_color_space = JCS_RGB;
  jpeg_start_decompress(&cinfo);
  *width = static_cast<int>(cinfo.output_width);
  *height = static_cast<int>(cinfo.output_height);
  size_t const stride = size_t(cinfo.output_width) * 3;
  try {
    rgb->assign(stride * cinfo.output_height, 0);
  } catch (...) {
    jpeg_destroy_decompress(&cinfo);
    throw;
  }
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = rgb->data() + size_t(cinfo.output_scanline) * stride;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return JpegOutcome::kDecoded;
}

}  // namespace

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
  std::vector<unsigned char> rgb;
  int w = 0, h = 0;
  JpegErrors errors;
  JpegOutcome const outcome = decodeJpegRgb(reinterpret_cast<unsigned char const*>(bytes.data()),
                                            static_cast<unsigned long>(bytes.size()), max_pixels, &rgb, &w, &h,
                                            &errors);
  if (outcome == JpegOutcome::kTooLarge)
    return resourceExhausted("image: JPEG of " + std::to_string(w) + "x" + std::to_string(h) + " pixels exceeds the limit");
  if (outcome == JpegOutcome::kFailed || w <= 0 || h <= 0)
    return invalidArgument(std::string("image: JPEG not decodable (") + errors.message + ")");
  Image img(w, h, 3);
  for (size_t i = 0; i < img.data.size(); ++i) img.data[i] = rgb[i] / 255.0;
  return img;
}

}  // namespace sigparam
