#include "gltf_quantization.h"

#include "sigparam/mesh/gltf_io.h"

#include <cmath>

#include "gltf_json_checks.h"

namespace sigparam::gltf {
namespace {

// obj[key] when it is an integer, else `absent`.
int intOr(json const& obj, char const* key, int absent) {
  auto it = obj.find(key);
  return it != obj.end() && it->is_number_integer() ? it->get<int>() : absent;
}

bool listed(json const& root, char const* key, char const* name) {
  for (auto const& x : arrayOrEmpty(root, key))
    if (x.is_string() && x.get<std::string>() == name) return true;
  return false;
}

// The numbers of t[key] (an array of `n` finite numbers) into out; absent keeps out.
Status numbers(json const& t, char const* key, size_t n, std::string const& where, Errors const& e,
               double* out) {
  auto it = t.find(key);
  if (it == t.end()) return Status::ok();
  if (n == 1 && it->is_number()) {
    out[0] = it->get<double>();
  } else if (it->is_array() && it->size() == n) {
    for (size_t i = 0; i < n; ++i) {
      if (!(*it)[i].is_number()) return e.invalid(where + ": '" + key + "' holds a non-number");
      out[i] = (*it)[i].get<double>();
    }
  } else {
    return e.invalid(where + ": '" + key + "' is not " + (n == 1 ? "a number" : std::to_string(n) + " numbers"));
  }
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(out[i])) return e.invalid(where + ": '" + key + "' is not finite");
  return Status::ok();
}

}  // namespace

bool usesMeshQuantization(json const& root) {
  return listed(root, "extensionsUsed", "KHR_mesh_quantization") ||
         listed(root, "extensionsRequired", "KHR_mesh_quantization");
}

Status texcoordDequantization(json const& root, int material, std::string const& ctx, Errors const& e,
                              std::vector<std::string>& warnings, Eigen::Matrix3d& out) {
  out.setIdentity();
  json const& materials = arrayOrEmpty(root, "materials");
  if (material < 0 || size_t(material) >= materials.size()) return Status::ok();
  json const& m = materials[size_t(material)];
  std::vector<std::pair<std::string, json const*>> infos;  // the material's textureInfos, in order
  if (auto pbr = m.find("pbrMetallicRoughness"); pbr != m.end() && pbr->is_object())
    for (char const* key : {"baseColorTexture", "metallicRoughnessTexture"})
      if (auto t = pbr->find(key); t != pbr->end() && t->is_object()) infos.emplace_back(key, &*t);
  for (char const* key : {"normalTexture", "occlusionTexture", "emissiveTexture"})
    if (auto t = m.find(key); t != m.end() && t->is_object()) infos.emplace_back(key, &*t);
  bool found = false;
  std::string first;
  for (auto const& [key, info] : infos) {
    json const* ext = nullptr;
    if (auto x = info->find("extensions"); x != info->end() && x->is_object())
      if (auto t = x->find("KHR_texture_transform"); t != x->end() && t->is_object()) ext = &*t;
    int set = intOr(*info, "texCoord", 0);
    if (ext) set = intOr(*ext, "texCoord", set);
    if (set != 0 || !ext) continue;
    std::string const where = ctx + ": material " + std::to_string(material) + " " + key + ": KHR_texture_transform";
    double offset[2] = {0, 0}, scale[2] = {1, 1}, rotation = 0;
    if (Status s = numbers(*ext, "offset", 2, where, e, offset); !s) return s;
    if (Status s = numbers(*ext, "scale", 2, where, e, scale); !s) return s;
    if (Status s = numbers(*ext, "rotation", 1, where, e, &rotation); !s) return s;
    Eigen::Matrix3d const matrix = textureTransformMatrix({offset[0], offset[1]}, rotation, {scale[0], scale[1]});
    if (!found) {
      out = matrix;
      first = key;
      found = true;
    } else if (matrix != out) {
      warnings.push_back(ctx + ": material " + std::to_string(material) + ": the KHR_texture_transform of " +
                         key + " differs from that of " + first + "; TEXCOORD_0 is dequantized with " + first + "'s");
    }
  }
  return Status::ok();
}

}  // namespace sigparam::gltf
