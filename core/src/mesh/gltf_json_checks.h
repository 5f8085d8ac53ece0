// Internal: the JSON pre-pass of the glTF reader. The document is parsed with nlohmann first and
// checked before tinygltf sees it: nesting depth, every integer field tinygltf stores in int/size_t
// (range), buffer byteLength, the extensions required, external URIs (refused unless a base
// directory is given).
#pragma once

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "glb_container.h"
#include "gltf_errors.h"
#include "sigparam/mesh/gltf_io.h"

namespace sigparam::gltf {

using nlohmann::json;

constexpr int kMaxJsonDepth = 64;
constexpr int64_t kMaxIndexField = std::numeric_limits<int32_t>::max();

// The JSON text of a .gltf (after an optional UTF-8 BOM and blanks it must open an object) or of
// a GLB's JSON chunk, parsed after checking its nesting depth.
Status parseJson(std::string_view text, Errors const& e, json& root);

// Integer property check: absent (unless required) or an integer in [lo, hi].
Status checkInt(json const& obj, char const* key, std::string const& where, Errors const& e,
                bool required, int64_t lo = 0, int64_t hi = kMaxIndexField);
// Absent, or an array of integers in [0, kMaxIndexField].
Status checkIntArray(json const& obj, char const* key, std::string const& where, Errors const& e);

// root[key] when it is an array, else an empty array.
json const& arrayOrEmpty(json const& root, char const* key);

// The checks above on every part of the document the reader uses (is_glb: buffer 0 may be the GLB's
// BIN chunk `glb`).
Status prevalidateJson(json const& root, bool is_glb, GlbParts const& glb, GltfLoadOptions const& o,
                       Errors const& e);

}  // namespace sigparam::gltf
