// keptMaterials and textureTransformMatrix (mesh/gltf_io.h): materials of a result, textures of a source.
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "sigparam/mesh/gltf_io.h"

namespace sigparam {
namespace {

using nlohmann::json;

// A glTF textureInfo: an object under a key ending in "Texture" (baseColorTexture,
// clearcoatTexture, ...) that names a texture by "index".
bool isTextureKey(std::string const& key, json const& value) {
  return key.size() >= 7 && key.compare(key.size() - 7, 7, "Texture") == 0 && value.is_object() &&
         value.contains("index");
}

bool namesTexture(json const& j) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      if (isTextureKey(it.key(), it.value()) || namesTexture(it.value())) return true;
  } else if (j.is_array()) {
    for (json const& e : j)
      if (namesTexture(e)) return true;
  }
  return false;
}

}  // namespace

KeptMaterials keptMaterials(std::string const& materials_json, GltfWriteOptions::Material filled) {
  using M = GltfWriteOptions::Material;
  auto replaced = [filled](std::string const& key) {
    switch (filled) {
      case M::kNone: return false;
      case M::kBaseColor: return key == "baseColorTexture";
      case M::kNormal: return key == "normalTexture";
      case M::kOcclusion: return key == "occlusionTexture";
      case M::kMetallicRoughness: return key == "metallicRoughnessTexture";
      case M::kOrm: return key == "occlusionTexture" || key == "metallicRoughnessTexture";
      case M::kEmissive: return key == "emissiveTexture";
    }
    return false;
  };
  KeptMaterials out;
  if (materials_json.empty()) return out;
  json const all = json::parse(materials_json, nullptr, false);
  if (!all.is_array()) return out;
  for (size_t i = 0; i < all.size(); ++i) {
    json m = all[i].is_object() ? all[i] : json::object();
    std::string dropped;
    auto drop = [&](json& parent, char const* key, std::string const& label) {
      if (parent.is_object() && parent.contains(key)) {
        parent.erase(key);
        if (!replaced(key)) dropped += (dropped.empty() ? "" : ", ") + label;
      }
    };
    for (char const* key : {"normalTexture", "occlusionTexture", "emissiveTexture"}) drop(m, key, key);
    if (m.contains("pbrMetallicRoughness")) {
      for (char const* key : {"baseColorTexture", "metallicRoughnessTexture"})
        drop(m["pbrMetallicRoughness"], key, key);
    }
    if (m.contains("extensions") && m["extensions"].is_object()) {
      json& ext = m["extensions"];
      for (auto it = ext.begin(); it != ext.end();) {
        if (namesTexture(it.value())) {
          dropped += (dropped.empty() ? "" : ", ") + it.key();
          it = ext.erase(it);
        } else {
          ++it;
        }
      }
      if (ext.empty()) m.erase("extensions");
    }
    if (!dropped.empty()) {
      std::string const name = m.contains("name") && m["name"].is_string() ? m["name"].get<std::string>() : "";
      out.warnings.push_back("material " + std::to_string(i) + (name.empty() ? "" : " '" + name + "'") +
                             ": kept without " + dropped + " (its textures map the input's UVs, which the atlas replaces)");
    }
    out.materials.push_back(m.dump());
  }
  return out;
}

Eigen::Matrix3d textureTransformMatrix(Eigen::Vector2d const& offset, double rotation, Eigen::Vector2d const& scale) {
  Eigen::Matrix3d t, r, sc;
  t << 1, 0, offset.x(), 0, 1, offset.y(), 0, 0, 1;
  r << std::cos(rotation), -std::sin(rotation), 0, std::sin(rotation), std::cos(rotation), 0, 0, 0, 1;
  sc << scale.x(), 0, 0, 0, scale.y(), 0, 0, 0, 1;
  return t * r * sc;
}

}  // namespace sigparam
