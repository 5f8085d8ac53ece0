#include "gltf_document.h"

#include <cctype>
#include <limits>

namespace sigparam::gltf {
namespace {

Status checkJsonDepth(std::string_view text, Errors const& e) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    char const c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      if (++depth > kMaxJsonDepth)
        return e.invalid("JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return Status::ok();
}

}  // namespace

Status readGltfDocument(std::string_view bytes, Errors const& e, std::vector<std::string>& warnings,
                        GltfDocument& doc) {
  if (bytes.empty()) return e.invalid("empty input (not glTF)");
  doc.is_glb = isGlb(bytes);
  std::string_view text = bytes;
  if (doc.is_glb) {
    if (Status s = parseGlb(bytes, e, doc.glb, warnings); !s) return s;
    text = doc.glb.json;
  } else {
    size_t i = 0;
    if (bytes.size() >= 3 && bytes.substr(0, 3) == "\xEF\xBB\xBF") i = 3;  // UTF-8 BOM
    while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
    if (i == bytes.size() || bytes[i] != '{')
      return e.invalid("not glTF: neither a GLB (magic 'glTF') nor a JSON object");
  }
  if (text.size() > std::numeric_limits<uint32_t>::max() / 2) return e.exhausted("glTF JSON too large");
  if (Status s = checkJsonDepth(text, e); !s) return s;
  try {
    doc.root = json::parse(text.begin(), text.end());
  } catch (std::exception const& ex) {
    return e.invalid(std::string("not glTF: JSON parse error: ") + shorten(ex.what(), 200));
  }
  if (!doc.root.is_object()) return e.invalid("the glTF JSON is not an object");
  return Status::ok();
}

}  // namespace sigparam::gltf
