// keptMaterials, keptTextures, carriedTextures, slotImages and textureTransformMatrix (mesh/gltf_io.h):
// materials of a result, textures of a source.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "sigparam/image/image_decode.h"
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

KeptMaterials keptMaterials(std::string const& materials_json, GltfWriteOptions::Material filled, bool uvs_kept) {
  return keptMaterials(materials_json, std::vector<GltfWriteOptions::Material>{filled}, uvs_kept);
}

KeptMaterials keptMaterials(std::string const& materials_json, std::vector<GltfWriteOptions::Material> const& filled,
                            bool uvs_kept, KeptTextures const* keep) {
  using M = GltfWriteOptions::Material;
  auto fills = [](M slot, std::string const& key) {
    switch (slot) {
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
  auto replaced = [&](std::string const& key) {
    return std::any_of(filled.begin(), filled.end(), [&](M slot) { return fills(slot, key); });
  };
  KeptMaterials out;
  if (materials_json.empty()) return out;
  json const all = json::parse(materials_json, nullptr, false);
  if (!all.is_array()) return out;
  for (size_t i = 0; i < all.size(); ++i) {
    json const in = all[i].is_object() ? all[i] : json::object();
    json m = json::object();
    std::string dropped, malformed;
    auto note = [](std::string& list, std::string const& what) { list += (list.empty() ? "" : ", ") + what; };
    auto isUnit = [](json const& v) { return v.is_number() && v.get<double>() >= 0 && v.get<double>() <= 1; };
    // A textureInfo of a slot the bake does not fill, kept when the result can carry its texture;
    // else `why` says what stops it.
    auto carry = [&](std::string const& key, json const& v, json& into, std::string& why) {
      if (!uvs_kept || !keep) return false;
      if (!v.is_object() || !v.contains("index") || !v["index"].is_number_integer()) {
        why = "its index is not a texture";
        return false;
      }
      int64_t const t = v["index"].get<int64_t>();
      if (t < 0 || size_t(t) >= keep->carriable.size() || !keep->carriable[size_t(t)]) {
        why = "its image is not PNG or JPEG bytes the bake has";
        return false;
      }
      json const* tt = nullptr;
      if (v.contains("extensions") && v["extensions"].is_object() && v["extensions"].contains("KHR_texture_transform"))
        tt = &v["extensions"]["KHR_texture_transform"];
      auto onSet0 = [](json const& j) {
        return !j.is_object() || !j.contains("texCoord") || (j["texCoord"].is_number_integer() && j["texCoord"].get<int64_t>() == 0);
      };
      if (!onSet0(v) || (tt && !onSet0(*tt))) {
        why = "it samples another UV set than TEXCOORD_0, which the result does not carry";
        return false;
      }
      // Its transform (glTF's defaults where absent), each field a finite number.
      Eigen::Vector2d offset(0, 0), scale(1, 1);
      double rotation = 0;
      if (tt) {
        auto pair = [](json const& j, char const* k, Eigen::Vector2d& out) {
          if (!j.contains(k)) return true;
          json const& a = j[k];
          if (!a.is_array() || a.size() != 2 || !a[0].is_number() || !a[1].is_number()) return false;
          out = Eigen::Vector2d(a[0].get<double>(), a[1].get<double>());
          return out.allFinite();
        };
        bool const ok = tt->is_object() && pair(*tt, "offset", offset) && pair(*tt, "scale", scale) &&
                        (!tt->contains("rotation") || ((*tt)["rotation"].is_number() &&
                                                       std::isfinite(rotation = (*tt)["rotation"].get<double>())));
        if (!ok) {
          why = "its KHR_texture_transform is malformed";
          return false;
        }
      }
      // The transform the loader applied to this material's quantized UVs, which they now carry.
      KeptTextures::Applied const applied = i < keep->applied.size() ? keep->applied[i] : KeptTextures::Applied{};
      if (applied.mixed) {
        why = "the material's primitives have both dequantized and float UVs";
        return false;
      }
      bool const applied_one = !applied.transform.isIdentity(1e-12);
      if (applied_one && !(textureTransformMatrix(offset, rotation, scale) - applied.transform).isZero(1e-9)) {
        why = "its KHR_texture_transform is not the one the quantized UVs were dequantized with";
        return false;
      }
      json info = json::object();
      info["index"] = t;
      if (key == "normalTexture" && v.contains("scale") && v["scale"].is_number()) info["scale"] = v["scale"];
      if (key == "occlusionTexture" && v.contains("strength") && isUnit(v["strength"])) info["strength"] = v["strength"];
      if (v.contains("extras")) info["extras"] = v["extras"];
      if (tt && !applied_one) {
        json clean = json::object();
        if (tt->contains("offset")) clean["offset"] = {offset.x(), offset.y()};
        if (tt->contains("rotation")) clean["rotation"] = rotation;
        if (tt->contains("scale")) clean["scale"] = {scale.x(), scale.y()};
        info["extensions"]["KHR_texture_transform"] = clean;
      }
      into[key] = std::move(info);
      out.textures.push_back(static_cast<int>(t));
      return true;
    };
    // A texture slot the bake does not fill: carried, or noted as dropped (with why, under keep).
    auto slot = [&](std::string const& key, json const& v, json& into) {
      std::string why;
      if (carry(key, v, into, why)) return;
      note(dropped, why.empty() ? key : key + " (" + why + ")");
    };
    auto unitArray = [&](json const& v, size_t n) {
      if (!v.is_array() || v.size() != n) return false;
      for (json const& e : v)
        if (!isUnit(e)) return false;
      return true;
    };
    // The properties glTF 2.0 defines, each kept only in its valid form (else noted as malformed):
    // the result must validate whatever the input held.
    for (auto it = in.begin(); it != in.end(); ++it) {
      std::string const& key = it.key();
      json const& v = it.value();
      if (key == "normalTexture" || key == "occlusionTexture" || key == "emissiveTexture") {
        if (!replaced(key)) slot(key, v, m);
      } else if (key == "name" ? v.is_string()
                 : key == "extras" ? true
                 : key == "doubleSided" ? v.is_boolean()
                 : key == "alphaCutoff" ? v.is_number() && v.get<double>() >= 0
                 : key == "alphaMode" ? v.is_string() && (v == "OPAQUE" || v == "MASK" || v == "BLEND")
                 : key == "emissiveFactor" ? unitArray(v, 3)
                                           : false) {
        m[key] = v;
      } else if (key == "pbrMetallicRoughness" && v.is_object()) {
        json pbr = json::object();
        for (auto p = v.begin(); p != v.end(); ++p) {
          if (p.key() == "baseColorTexture" || p.key() == "metallicRoughnessTexture") {
            if (!replaced(p.key())) slot(p.key(), p.value(), pbr);
          } else if (p.key() == "baseColorFactor" ? unitArray(p.value(), 4)
                     : p.key() == "metallicFactor" || p.key() == "roughnessFactor" ? isUnit(p.value())
                     : p.key() == "extras") {
            pbr[p.key()] = p.value();
          } else {
            note(malformed, "pbrMetallicRoughness." + p.key());
          }
        }
        m["pbrMetallicRoughness"] = std::move(pbr);
      } else if (key == "extensions" && v.is_object()) {
        json ext = json::object();
        for (auto e = v.begin(); e != v.end(); ++e) {
          if (!e.value().is_object()) {
            note(malformed, e.key());
          } else if (namesTexture(e.value())) {
            note(dropped, uvs_kept && keep ? e.key() + " (a material extension's textures are not carried)" : e.key());
          } else {
            ext[e.key()] = e.value();
          }
        }
        if (!ext.empty()) m["extensions"] = std::move(ext);
      } else {
        note(malformed, key);
      }
    }
    std::string const name = m.contains("name") ? m["name"].get<std::string>() : "";
    std::string const label = "material " + std::to_string(i) + (name.empty() ? "" : " '" + name + "'");
    if (!dropped.empty())
      out.warnings.push_back(label + ": kept without " + dropped +
                             (uvs_kept && keep ? std::string()
                              : uvs_kept ? " (the result keeps the input's UVs, so they still fit, but it does not carry the "
                                           "input's images: attach them again from the input)"
                                         : " (its textures map the input's UVs, which the atlas replaces)"));
    if (!malformed.empty())
      out.warnings.push_back(label + ": " + malformed + " dropped (not valid glTF 2.0, or unknown)");
    out.materials.push_back(m.dump());
  }
  std::sort(out.textures.begin(), out.textures.end());
  out.textures.erase(std::unique(out.textures.begin(), out.textures.end()), out.textures.end());
  return out;
}

namespace {
json arrayOf(std::string const& text) {
  json const j = json::parse(text.empty() ? std::string("[]") : text, nullptr, false);
  return j.is_array() ? j : json::array();
}
// Texture t's image in `file`, when it is PNG or JPEG bytes at hand; else null.
GltfImageInfo const* carriableImage(LoadedMesh const& file, json const& textures, size_t t) {
  if (t >= textures.size() || !textures[t].is_object() || !textures[t].contains("source") ||
      !textures[t]["source"].is_number_integer())
    return nullptr;
  int64_t const i = textures[t]["source"].get<int64_t>();
  if (i < 0 || size_t(i) >= file.images.size()) return nullptr;
  return imageMimeType(file.images[size_t(i)].bytes).empty() ? nullptr : &file.images[size_t(i)];
}
}  // namespace

KeptTextures keptTextures(LoadedMesh const& file) {
  KeptTextures out;
  json const textures = arrayOf(file.materials.textures_json);
  for (size_t t = 0; t < textures.size(); ++t) out.carriable.push_back(carriableImage(file, textures, t) != nullptr);
  std::vector<char> seen;
  for (GltfPrimitiveSource const& p : file.primitives) {
    if (p.material < 0) continue;
    size_t const m = size_t(p.material);
    if (out.applied.size() <= m) {
      out.applied.resize(m + 1);
      seen.resize(m + 1, 0);
    }
    KeptTextures::Applied& a = out.applied[m];
    if (seen[m] && !(a.transform - p.texcoord_transform).isZero(1e-12)) a.mixed = true;
    if (!seen[m]) a.transform = p.texcoord_transform;
    seen[m] = 1;
  }
  return out;
}

std::vector<GltfWriteOptions::CarriedTexture> carriedTextures(LoadedMesh const& file, std::vector<int> const& textures) {
  json const all = arrayOf(file.materials.textures_json), samplers = arrayOf(file.materials.samplers_json);
  std::vector<GltfWriteOptions::CarriedTexture> out;
  for (int t : textures) {
    GltfImageInfo const* image = t >= 0 ? carriableImage(file, all, size_t(t)) : nullptr;
    if (!image) continue;
    GltfWriteOptions::CarriedTexture c;
    c.input = t;
    c.image = static_cast<int>(image - file.images.data());  // textures of one image share it
    c.image_bytes = image->bytes;
    c.mime_type = std::string(imageMimeType(image->bytes));
    json const& texture = all[size_t(t)];
    if (texture.contains("sampler") && texture["sampler"].is_number_integer()) {
      int64_t const si = texture["sampler"].get<int64_t>();
      if (si >= 0 && size_t(si) < samplers.size() && samplers[size_t(si)].is_object()) {
        json const& in = samplers[size_t(si)];
        json sampler = json::object();
        auto oneOf = [&](char const* key, std::initializer_list<int> values) {
          if (in.contains(key) && in[key].is_number_integer() &&
              std::find(values.begin(), values.end(), in[key].get<int>()) != values.end())
            sampler[key] = in[key];
        };
        oneOf("magFilter", {9728, 9729});
        oneOf("minFilter", {9728, 9729, 9984, 9985, 9986, 9987});
        oneOf("wrapS", {33071, 33648, 10497});
        oneOf("wrapT", {33071, 33648, 10497});
        c.sampler_json = sampler.dump();
      }
    }
    out.push_back(std::move(c));
  }
  return out;
}

Result<std::vector<int>> slotImages(LoadedMesh const& file, GltfWriteOptions::Material slot) {
  using M = GltfWriteOptions::Material;
  json const materials = file.materials.materials_json.empty() ? json::array()
                                                              : json::parse(file.materials.materials_json, nullptr, false);
  json const textures = file.materials.textures_json.empty() ? json::array()
                                                            : json::parse(file.materials.textures_json, nullptr, false);
  if (!materials.is_array() || !textures.is_array()) return invalidArgument("materials: not JSON arrays");
  std::vector<int> out;
  for (size_t p = 0; p < file.primitives.size(); ++p) {
    int const m = file.primitives[p].material;
    int image = -1;
    if (m >= 0 && size_t(m) < materials.size() && materials[size_t(m)].is_object()) {
      json const& mat = materials[size_t(m)];
      json const* info = nullptr;
      auto under = [&](json const& obj, char const* key) -> json const* {
        return obj.is_object() && obj.contains(key) ? &obj[key] : nullptr;
      };
      json const* pbr = under(mat, "pbrMetallicRoughness");
      switch (slot) {
        case M::kNone: break;
        case M::kBaseColor: info = pbr ? under(*pbr, "baseColorTexture") : nullptr; break;
        case M::kMetallicRoughness:
        case M::kOrm: info = pbr ? under(*pbr, "metallicRoughnessTexture") : nullptr; break;
        case M::kNormal: info = under(mat, "normalTexture"); break;
        case M::kOcclusion: info = under(mat, "occlusionTexture"); break;
        case M::kEmissive: info = under(mat, "emissiveTexture"); break;
      }
      if (info && info->is_object() && info->contains("index") && (*info)["index"].is_number_integer()) {
        int64_t const t = (*info)["index"].get<int64_t>();
        if (t >= 0 && size_t(t) < textures.size() && textures[size_t(t)].is_object() &&
            textures[size_t(t)].contains("source") && textures[size_t(t)]["source"].is_number_integer()) {
          int64_t const i = textures[size_t(t)]["source"].get<int64_t>();
          if (i >= 0 && size_t(i) < file.images.size()) image = static_cast<int>(i);
        }
      }
    }
    out.push_back(image);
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
