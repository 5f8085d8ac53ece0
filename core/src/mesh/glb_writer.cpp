#include "glb_writer.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <set>

#include "glb_container.h"

namespace sigparam::gltf {

Status checkWrite(Mesh const& mesh, GltfWriteOptions const& options, json& extras) {
  if (Status s = validateMesh(mesh, "writeGlb"); !s) return s;
  if (mesh.numFaces() == 0) return invalidArgument("writeGlb: the mesh has no faces");
  if (!options.asset_extras_json.empty()) {
    try {
      extras = json::parse(options.asset_extras_json);
    } catch (std::exception const& ex) {
      return invalidArgument(std::string("writeGlb: asset_extras_json is not JSON: ") + ex.what());
    }
    if (!extras.is_object()) return invalidArgument("writeGlb: asset_extras_json is not an object");
  }
  if ((options.material != GltfWriteOptions::Material::kNone || !options.material_textures.empty()) && !mesh.hasUV())
    return invalidArgument("writeGlb: a material texture needs TEXCOORD_0 (mesh.UV)");
  return Status::ok();
}

template <typename T>
void GlbBuilder::appendRaw(T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  bin_.append(b, sizeof(T));
}

Result<json> GlbBuilder::addPrimitive(Mesh const& mesh) {
  std::vector<std::pair<std::string, Eigen::MatrixXd>> streams;
  streams.emplace_back("POSITION", mesh.V);
  if (auto it = mesh.attributes.find("NORMAL"); it != mesh.attributes.end()) {
    if (it->second.cols() != 3) return invalidArgument("writeGlb: NORMAL must have 3 columns");
    streams.emplace_back("NORMAL", it->second);
  }
  if (auto it = mesh.attributes.find("TANGENT"); it != mesh.attributes.end()) {
    if (it->second.cols() != 4) return invalidArgument("writeGlb: TANGENT must have 4 columns");
    if (!mesh.hasAttribute("NORMAL")) return invalidArgument("writeGlb: TANGENT needs NORMAL");
    streams.emplace_back("TANGENT", it->second);
  }
  if (mesh.hasUV()) streams.emplace_back("TEXCOORD_0", mesh.UV);
  if (auto it = mesh.attributes.find("COLOR_0"); it != mesh.attributes.end()) {
    if (it->second.cols() != 3 && it->second.cols() != 4)
      return invalidArgument("writeGlb: COLOR_0 must have 3 or 4 columns");
    streams.emplace_back("COLOR_0", it->second);
  }
  for (auto const& [an, a] : mesh.attributes) {
    if (an.empty() || an[0] != '_') continue;
    if (a.cols() < 1 || a.cols() > 4)
      return invalidArgument("writeGlb: attribute " + an + " has " + std::to_string(a.cols()) +
                             " columns (1 to 4 supported)");
    streams.emplace_back(an, a);
  }
  static char const* const kTypes[] = {"", "SCALAR", "VEC2", "VEC3", "VEC4"};
  int const nv = mesh.numVertices();
  json attributes = json::object();
  for (auto const& [an, a] : streams) {
    int const cols = static_cast<int>(a.cols());
    size_t const offset = bin_.size();
    std::vector<float> mn(size_t(cols), std::numeric_limits<float>::infinity());
    std::vector<float> mx(size_t(cols), -std::numeric_limits<float>::infinity());
    for (int v = 0; v < nv; ++v) {
      for (int k = 0; k < cols; ++k) {
        float const f = static_cast<float>(a(v, k));
        if (!std::isfinite(f))
          return invalidArgument("writeGlb: " + an + " of vertex " + std::to_string(v) +
                                 " is not finite in float32");
        mn[size_t(k)] = std::min(mn[size_t(k)], f);
        mx[size_t(k)] = std::max(mx[size_t(k)], f);
        appendRaw(f);
      }
    }
    views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bin_.size() - offset},
                      {"target", 34962}});
    json acc = {{"bufferView", views_.size() - 1}, {"componentType", 5126}, {"count", nv},
                {"type", kTypes[cols]}};
    if (an == "POSITION") {
      acc["min"] = json::array();
      acc["max"] = json::array();
      for (int k = 0; k < cols; ++k) {
        acc["min"].push_back(double(mn[size_t(k)]));
        acc["max"].push_back(double(mx[size_t(k)]));
      }
    }
    accessors_.push_back(acc);
    attributes[an] = accessors_.size() - 1;
  }
  size_t const offset = bin_.size();
  for (int f = 0; f < mesh.numFaces(); ++f)
    for (int k = 0; k < 3; ++k) appendRaw(static_cast<uint32_t>(mesh.F(f, k)));
  views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bin_.size() - offset},
                    {"target", 34963}});
  accessors_.push_back({{"bufferView", views_.size() - 1}, {"componentType", 5125},
                        {"count", mesh.numFaces() * 3}, {"type", "SCALAR"}});
  return json{{"attributes", attributes}, {"indices", accessors_.size() - 1}, {"mode", 4}};
}

namespace {

// The baked texture `index` in its slot of `material` (GltfWriteOptions::Material).
void setBakedSlot(json& material, GltfWriteOptions::Material slot, int index) {
  using M = GltfWriteOptions::Material;
  json texture = {{"index", index}};
  auto pbr = [&]() -> json& {
    if (!material.contains("pbrMetallicRoughness") || !material["pbrMetallicRoughness"].is_object())
      material["pbrMetallicRoughness"] = json::object();
    return material["pbrMetallicRoughness"];
  };
  switch (slot) {
    case M::kNone:
      break;
    case M::kBaseColor:
      pbr()["baseColorTexture"] = texture;
      pbr().erase("baseColorFactor");
      break;
    case M::kNormal:
      material["normalTexture"] = {{"index", index}, {"scale", 1.0}};
      break;
    case M::kOrm:
    case M::kOcclusion:
      material["occlusionTexture"] = {{"index", index}, {"strength", 1.0}};
      if (slot == M::kOcclusion) break;
      [[fallthrough]];
    case M::kMetallicRoughness:
      pbr()["metallicRoughnessTexture"] = texture;
      pbr()["metallicFactor"] = 1.0;
      pbr()["roughnessFactor"] = 1.0;
      break;
    case M::kEmissive:
      material["emissiveTexture"] = texture;
      material["emissiveFactor"] = {1.0, 1.0, 1.0};
      break;
  }
}

}  // namespace

Result<std::string> GlbBuilder::finish(json doc, json const& extras, GltfWriteOptions const& options) {
  doc["asset"] = {{"version", "2.0"}, {"generator", options.generator}};
  if (!extras.is_null()) doc["asset"]["extras"] = extras;
  // Texture 0 (material, embedded_png / texture_uri), then more_textures.
  std::vector<GltfWriteOptions::Texture> textures;
  if (options.material != GltfWriteOptions::Material::kNone)
    textures.push_back({options.material, options.texture_uri, options.embedded_png});
  for (GltfWriteOptions::Texture const& t : options.more_textures) textures.push_back(t);
  size_t const shared = textures.size();
  std::map<int, std::pair<size_t, size_t>> own;  // input material -> its textures [first, end)
  for (GltfWriteOptions::MaterialTextures const& m : options.material_textures) {
    size_t const first = textures.size();
    for (GltfWriteOptions::Texture const& t : m.textures) textures.push_back(t);
    own[m.material] = {first, textures.size()};
  }
  bool const baked = !textures.empty();
  std::set<std::string> extensions;  // of the materials and their textureInfos: extensionsUsed
  json images = json::array(), texture_list = json::array(), samplers = json::array();
  auto embed = [&](std::string const& bytes, char const* mime) {
    pad4();
    size_t const offset = bin_.size();
    bin_ += bytes;
    views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bin_.size() - offset}});
    return json{{"bufferView", views_.size() - 1}, {"mimeType", mime}};
  };
  if (baked) {
    for (size_t i = 0; i < textures.size(); ++i) {
      images.push_back(!textures[i].embedded_png.empty() ? embed(textures[i].embedded_png, "image/png")
                                                         : json{{"uri", textures[i].uri}});
      texture_list.push_back({{"sampler", 0}, {"source", i}});
    }
    samplers.push_back({{"magFilter", 9729}, {"minFilter", 9729}, {"wrapS", 33071}, {"wrapT", 33071}});
  }
  // The input's textures the kept materials still name (--uv keep), after the baked ones: those an
  // output material names, each image once.
  std::set<int> named;
  auto textureOf = [](json const& owner, char const* key) {
    return owner.is_object() && owner.contains(key) && owner[key].is_object() && owner[key].contains("index") &&
                   owner[key]["index"].is_number_integer()
               ? owner[key]["index"].get<int>()
               : -1;
  };
  if (!options.carried_textures.empty()) {
    std::set<int> used;  // the input materials some primitive has
    for (auto const& m : doc["meshes"])
      for (auto const& p : m["primitives"]) {
        int const input = p.contains("material") ? p["material"].get<int>() : -1;
        if (input >= 0 && input < static_cast<int>(options.input_materials.size())) used.insert(input);
      }
    for (int input : used) {
      json const mat = json::parse(options.input_materials[size_t(input)], nullptr, false);
      for (char const* key : {"normalTexture", "occlusionTexture", "emissiveTexture"}) named.insert(textureOf(mat, key));
      if (mat.is_object() && mat.contains("pbrMetallicRoughness"))
        for (char const* key : {"baseColorTexture", "metallicRoughnessTexture"})
          named.insert(textureOf(mat["pbrMetallicRoughness"], key));
    }
  }
  std::map<int, int> carried;        // input texture -> output texture
  std::map<int, size_t> image_of;    // input image -> output image
  for (GltfWriteOptions::CarriedTexture const& t : options.carried_textures) {
    if (!named.count(t.input)) continue;
    auto const shared = t.image >= 0 ? image_of.find(t.image) : image_of.end();
    json texture = {{"source", shared != image_of.end() ? shared->second : images.size()}};
    if (shared == image_of.end()) {
      if (t.image >= 0) image_of[t.image] = images.size();
      images.push_back(embed(t.image_bytes, t.mime_type == "image/jpeg" ? "image/jpeg" : "image/png"));
    }
    json const sampler = t.sampler_json.empty() ? json() : json::parse(t.sampler_json, nullptr, false);
    if (sampler.is_object()) {
      texture["sampler"] = samplers.size();
      samplers.push_back(sampler);
    }
    carried[t.input] = static_cast<int>(texture_list.size());
    texture_list.push_back(std::move(texture));
  }
  if (!images.empty()) doc["images"] = std::move(images);
  if (!samplers.empty()) doc["samplers"] = std::move(samplers);
  if (!texture_list.empty()) doc["textures"] = std::move(texture_list);
  // A kept material's textureInfos name input textures: renumbered, or left out when not carried.
  auto renumber = [&](json& owner, char const* key) {
    if (!owner.is_object() || !owner.contains(key)) return;
    json& info = owner[key];
    auto const it = info.is_object() && info.contains("index") && info["index"].is_number_integer()
                        ? carried.find(info["index"].get<int>())
                        : carried.end();
    if (it == carried.end()) {
      owner.erase(key);
      return;
    }
    info["index"] = it->second;
    if (info.contains("extensions") && info["extensions"].is_object())
      for (auto e = info["extensions"].begin(); e != info["extensions"].end(); ++e) extensions.insert(e.key());
  };
  // Each primitive's "material" holds its input material's index until here (or nothing).
  json materials = json::array();
  std::map<int, int> output_of;  // input material (-1: none) -> output material
  for (auto& m : doc["meshes"])
    for (auto& p : m["primitives"]) {
      int input = p.contains("material") ? p["material"].get<int>() : -1;
      if (input >= static_cast<int>(options.input_materials.size())) input = -1;
      p.erase("material");
      if (input < 0 && !baked) continue;
      auto [it, added] = output_of.emplace(input, static_cast<int>(materials.size()));
      if (added) {
        json material = input >= 0 ? json::parse(options.input_materials[size_t(input)], nullptr, false) : json();
        if (!material.is_object())
          material = {{"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}};
        for (char const* key : {"normalTexture", "occlusionTexture", "emissiveTexture"}) renumber(material, key);
        if (material.contains("pbrMetallicRoughness"))
          for (char const* key : {"baseColorTexture", "metallicRoughnessTexture"})
            renumber(material["pbrMetallicRoughness"], key);
        auto const mine = own.find(input);
        auto const [first, end] = mine != own.end() ? mine->second : std::pair<size_t, size_t>{0, shared};
        for (size_t i = first; i < end; ++i) setBakedSlot(material, textures[i].slot, static_cast<int>(i));
        if (material.contains("extensions") && material["extensions"].is_object())
          for (auto e = material["extensions"].begin(); e != material["extensions"].end(); ++e) extensions.insert(e.key());
        materials.push_back(std::move(material));
      }
      p["material"] = it->second;
    }
  if (!materials.empty()) doc["materials"] = std::move(materials);
  if (!extensions.empty()) doc["extensionsUsed"] = std::vector<std::string>(extensions.begin(), extensions.end());
  pad4();
  doc["buffers"] = json::array({{{"byteLength", bin_.size()}}});
  doc["bufferViews"] = views_;
  doc["accessors"] = accessors_;
  return assembleGlb(doc.dump(-1, ' ', false, json::error_handler_t::replace), bin_, true, "writeGlb");
}

Result<std::string> writeSingleNode(Mesh const& mesh, json const& extras, GltfWriteOptions const& options,
                                    int input_material) {
  GlbBuilder builder;
  Result<json> primitive = builder.addPrimitive(mesh);
  if (!primitive) return primitive.status();
  if (input_material >= 0) (*primitive)["material"] = input_material;
  json doc;
  doc["meshes"] = json::array({{{"primitives", json::array({*primitive})}}});
  doc["nodes"] = json::array({{{"mesh", 0}}});
  doc["scenes"] = json::array({{{"nodes", json::array({0})}}});
  doc["scene"] = 0;
  return builder.finish(std::move(doc), extras, options);
}

}  // namespace sigparam::gltf

namespace sigparam {

Result<std::string> writeGlb(Mesh const& mesh, GltfWriteOptions const& options) {
  gltf::json extras;
  if (Status s = gltf::checkWrite(mesh, options, extras); !s) return s;
  return gltf::writeSingleNode(mesh, extras, options);
}

}  // namespace sigparam
