// Internal: the JSON pre-pass of the glTF reader. The document parsed by readGltfDocument is
// checked before tinygltf sees it: every integer field tinygltf stores in int/size_t (range),
// buffer byteLength and where each buffer's bytes are, the extensions required.
#pragma once

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "gltf_document.h"
#include "gltf_errors.h"

namespace sigparam::gltf {

constexpr int64_t kMaxIndexField = std::numeric_limits<int32_t>::max();

// Integer property check: absent (unless required) or an integer in [lo, hi].
Status checkInt(json const& obj, char const* key, std::string const& where, Errors const& e,
                bool required, int64_t lo = 0, int64_t hi = kMaxIndexField);
// Absent, or an array of integers in [0, kMaxIndexField].
Status checkIntArray(json const& obj, char const* key, std::string const& where, Errors const& e);

// True when buffer (a JSON object) is a fallback buffer of EXT_meshopt_compression: it holds no
// data, the views over it are decoded from other bytes (gltf_meshopt).
bool isMeshoptFallback(json const& buffer);

// root[key] when it is an array, else an empty array.
json const& arrayOrEmpty(json const& root, char const* key);

// The checks above on every part of the document the reader uses (in a GLB, buffer 0 may be its
// BIN chunk).
Status prevalidateJson(GltfDocument const& doc, Errors const& e);

}  // namespace sigparam::gltf
