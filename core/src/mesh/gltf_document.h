// Internal: the bytes of a glTF file to its JSON document and BIN chunk. A GLB (told by its magic)
// has its container checked (glb_container); otherwise the bytes must be a JSON object (after an
// optional UTF-8 BOM and blanks). The JSON is parsed with nlohmann after its nesting depth is
// checked. Shared by the loader and the packer.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "glb_container.h"
#include "gltf_errors.h"

namespace sigparam::gltf {

using nlohmann::json;

constexpr int kMaxJsonDepth = 64;

struct GltfDocument {
  bool is_glb = false;
  GlbParts glb;  // the chunks of a GLB (views into the given bytes)
  json root;
};

// Container checks (warnings for unknown chunks) and the parsed JSON.
Status readGltfDocument(std::string_view bytes, Errors const& e, std::vector<std::string>& warnings,
                        GltfDocument& doc);

}  // namespace sigparam::gltf
