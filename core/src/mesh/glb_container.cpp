#include "glb_container.h"

#include <limits>

namespace sigparam::gltf {

uint32_t readU32(char const* p) {
  unsigned char const* u = reinterpret_cast<unsigned char const*>(p);
  return uint32_t(u[0]) | (uint32_t(u[1]) << 8) | (uint32_t(u[2]) << 16) | (uint32_t(u[3]) << 24);
}

void appendU32(std::string& s, uint32_t v) {
  for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

bool isGlb(std::string_view bytes) { return bytes.size() >= 4 && readU32(bytes.data()) == kGlbMagic; }

Status parseGlb(std::string_view bytes, Errors const& e, GlbParts& out,
                std::vector<std::string>& warnings) {
  size_t const size = bytes.size();
  if (size < 12)
    return e.invalid("truncated GLB: " + std::to_string(size) + " bytes, the header needs 12");
  uint32_t const version = readU32(bytes.data() + 4);
  uint32_t const length = readU32(bytes.data() + 8);
  if (version != 2)
    return e.invalid("unsupported GLB version " + std::to_string(version) + " (expected 2)");
  if (length > size)
    return e.invalid("truncated GLB: header declares total length " + std::to_string(length) +
                     " but only " + std::to_string(size) + " bytes were given");
  if (length < size)
    return e.invalid("bad GLB total length: header declares " + std::to_string(length) +
                     " bytes but " + std::to_string(size) + " bytes were given");
  size_t offset = 12;
  int chunk = 0;
  bool has_json = false;
  while (offset < length) {
    size_t const left = length - offset;
    if (left < 8)
      return e.invalid("bad GLB chunk " + std::to_string(chunk) + ": header at offset " +
                       std::to_string(offset) + " needs 8 bytes, " + std::to_string(left) +
                       " left");
    uint32_t const clen = readU32(bytes.data() + offset);
    uint32_t const ctype = readU32(bytes.data() + offset + 4);
    if (clen > left - 8)
      return e.invalid("bad GLB chunk length: chunk " + std::to_string(chunk) + " declares " +
                       std::to_string(clen) + " bytes but only " + std::to_string(left - 8) +
                       " remain");
    std::string_view const data = bytes.substr(offset + 8, clen);
    if (chunk == 0) {
      if (ctype != kChunkJson) return e.invalid("bad GLB: the first chunk is not JSON");
      out.json = data;
      has_json = true;
    } else if (ctype == kChunkBin) {
      if (chunk != 1) return e.invalid("bad GLB: the BIN chunk must be the second chunk");
      out.bin = data;
      out.has_bin = true;
    } else if (ctype == kChunkJson) {
      return e.invalid("bad GLB: more than one JSON chunk");
    } else {
      warnings.push_back("GLB chunk " + std::to_string(chunk) + " of unknown type ignored");
    }
    if (clen % 4 != 0)
      warnings.push_back("GLB chunk " + std::to_string(chunk) + " length " + std::to_string(clen) +
                         " is not a multiple of 4");
    offset += 8 + size_t(clen);
    ++chunk;
  }
  if (!has_json) return e.invalid("bad GLB: no JSON chunk");
  return Status::ok();
}

Result<std::string> assembleGlb(std::string json_text, std::string_view bin, bool has_bin,
                                std::string const& what) {
  json_text.append((4 - json_text.size() % 4) % 4, ' ');
  size_t const bin_padded = has_bin ? (bin.size() + 3) & ~size_t(3) : 0;
  uint64_t const total = 12 + 8 + uint64_t(json_text.size()) + (has_bin ? 8 + uint64_t(bin_padded) : 0);
  if (total > std::numeric_limits<uint32_t>::max())
    return resourceExhausted(what + ": the GLB would exceed 4 GiB");
  std::string glb;
  glb.reserve(size_t(total));
  appendU32(glb, kGlbMagic);
  appendU32(glb, 2);
  appendU32(glb, uint32_t(total));
  appendU32(glb, uint32_t(json_text.size()));
  appendU32(glb, kChunkJson);
  glb += json_text;
  if (has_bin) {
    appendU32(glb, uint32_t(bin_padded));
    appendU32(glb, kChunkBin);
    glb.append(bin.data(), bin.size());
    glb.append(bin_padded - bin.size(), '\0');
  }
  return glb;
}

}  // namespace sigparam::gltf
