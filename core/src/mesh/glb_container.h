// Internal: the GLB container (docs/FORMAT.md §1): a 12-byte header, a JSON chunk, an optional BIN
// chunk. parseGlb checks every length against the given bytes before anything else reads them;
// assembleGlb is the one place a GLB is put together (the writer's and the packer's).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "gltf_errors.h"
#include "sigparam/util/status.h"

namespace sigparam::gltf {

constexpr uint32_t kGlbMagic = 0x46546C67;   // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;   // "BIN\0"

// The little-endian uint32 at p; appends v little-endian.
uint32_t readU32(char const* p);
void appendU32(std::string& s, uint32_t v);

// True when bytes start with the GLB magic.
bool isGlb(std::string_view bytes);

// The chunks of a checked GLB (views into the given bytes).
struct GlbParts {
  std::string_view json;
  std::string_view bin;
  bool has_bin = false;
};

// Checks the header and every chunk length of bytes (which start with the magic) and finds the JSON
// and BIN chunks; unknown chunks and lengths not a multiple of 4 are warnings.
Status parseGlb(std::string_view bytes, Errors const& e, GlbParts& out, std::vector<std::string>& warnings);

// A GLB of json_text (padded with spaces to 4 bytes) and, when has_bin, a BIN chunk holding bin
// (padded with zeros). RESOURCE_EXHAUSTED "<what>: the GLB would exceed 4 GiB" beyond 4 GiB.
Result<std::string> assembleGlb(std::string json_text, std::string_view bin, bool has_bin,
                                std::string const& what);

}  // namespace sigparam::gltf
