// makeMaterialValues and makeSurfaceSignal (signal/texture_signal.h).
#include "sigparam/signal/texture_signal.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "sigparam/image/image.h"
#include "sigparam/image/image_decode.h"
#include "sigparam/mesh/tangents.h"

namespace sigparam {
namespace {

using nlohmann::json;

constexpr int kRepeat = 10497, kClamp = 33071, kMirrored = 33648;

// A texel index wrapped into [0, n) by a glTF wrap mode.
int wrapIndex(int i, int n, int mode) {
  if (mode == kClamp) return std::clamp(i, 0, n - 1);
  if (mode == kMirrored) {
    int const period = 2 * n;
    int k = ((i % period) + period) % period;
    return k < n ? k : period - 1 - k;
  }
  return ((i % n) + n) % n;
}

// A texture's texels, RGB, as float (12 B per texel): sRGB-decoded for colour slots, as stored for
// the others.
struct LinearImage {
  int width = 0, height = 0;
  std::vector<float> rgb;
  float at(int i, int j, int k) const { return rgb[(size_t(j) * size_t(width) + size_t(i)) * 3 + size_t(k)]; }
};

// sRGB decoding of a stored channel c = q / 255 or q / 65535: by a table of the 65,536 16-bit values
// (an 8-bit q is the 16-bit q · 257, exactly).
float srgbToLinear(double c) {
  static std::vector<float> const table = [] {
    std::vector<float> t(65536);
    for (size_t q = 0; q < t.size(); ++q) t[q] = static_cast<float>(srgbDecode(double(q) / 65535));
    return t;
  }();
  return table[size_t(std::lround(std::clamp(c, 0.0, 1.0) * 65535))];
}

// One textureInfo of a material, ready to sample.
struct TextureRef {
  std::shared_ptr<LinearImage const> image;  // shared by every textureInfo naming the same image
  int wrap_s = kRepeat, wrap_t = kRepeat;
  Eigen::Matrix3d transform = Eigen::Matrix3d::Identity();  // KHR_texture_transform
  int set = 0;  // the TEXCOORD_n it samples (textureInfo texCoord)

  // Bilinear at uv (the texel centres of docs/FORMAT.md §3), the wrap modes applied per texel.
  void sample(Eigen::Vector2d const& uv, double* rgb) const {
    LinearImage const& linear = *image;
    double const x = uv.x() * linear.width - 0.5, y = uv.y() * linear.height - 0.5;
    if (!std::isfinite(x) || !std::isfinite(y)) {
      std::fill(rgb, rgb + 3, 0.0);
      return;
    }
    double const fx = std::floor(x), fy = std::floor(y);
    double const tx = x - fx, ty = y - fy;
    int const i0 = static_cast<int>(std::clamp(fx, -1e9, 1e9)), j0 = static_cast<int>(std::clamp(fy, -1e9, 1e9));
    int const ia = wrapIndex(i0, linear.width, wrap_s), ib = wrapIndex(i0 + 1, linear.width, wrap_s);
    int const ja = wrapIndex(j0, linear.height, wrap_t), jb = wrapIndex(j0 + 1, linear.height, wrap_t);
    for (int k = 0; k < 3; ++k) {
      rgb[k] = (1 - ty) * ((1 - tx) * linear.at(ia, ja, k) + tx * linear.at(ib, ja, k)) +
               ty * ((1 - tx) * linear.at(ia, jb, k) + tx * linear.at(ib, jb, k));
    }
  }
};

// What one material gives at a point: channel k = offset[k] + scale[k] · (texture[which[k]] channel
// source[k], 1 without that texture), times COLOR_0 for the base colour.
struct MaterialRule {
  TextureRef textures[2];
  bool has[2] = {false, false};
  int which[3] = {0, 0, 0};
  int source[3] = {0, 1, 2};
  double offset[3] = {0, 0, 0};
  double scale[3] = {1, 1, 1};
};

class MaterialValues final : public SurfaceValues {
 public:
  int channels() const override { return 3; }
  void at(int face, Eigen::Vector3d const& b, double* out) const override {
    int const p = face < static_cast<int>(face_primitive_.size()) ? face_primitive_[size_t(face)] : -1;
    int const m = p >= 0 && p < static_cast<int>(primitive_material_.size()) ? primitive_material_[size_t(p)] : -1;
    MaterialRule const& r = m >= 0 ? materials_[size_t(m)] : default_;
    double tex[2][3] = {{1, 1, 1}, {1, 1, 1}};
    if (r.has[0] || r.has[1]) {
      for (int t = 0; t < 2; ++t) {
        if (!r.has[t]) continue;
        int const set = r.textures[t].set;
        MatrixX2d const& coords = set == 0 ? UV_ : sets_[size_t(set)];
        Eigen::Vector2d uv = Eigen::Vector2d::Zero();
        for (int k = 0; k < 3; ++k) uv += b[k] * coords.row(F_(face, k)).transpose();
        // The loader applied TEXCOORD_0's transform where it dequantized it; the other sets are as stored.
        Eigen::Vector2d const at_uv = set == 0 && p >= 0 && p < static_cast<int>(uv_transformed_.size()) &&
                                              uv_transformed_[size_t(p)]
                                          ? uv
                                          : Eigen::Vector2d((r.textures[t].transform * Eigen::Vector3d(uv.x(), uv.y(), 1)).head<2>());
        r.textures[t].sample(at_uv, tex[t]);
      }
    }
    for (int k = 0; k < 3; ++k) {
      double c = 1;
      if (colors_.rows() > 0)
        c = b[0] * colors_(F_(face, 0), k) + b[1] * colors_(F_(face, 1), k) + b[2] * colors_(F_(face, 2), k);
      out[k] = (r.offset[k] + r.scale[k] * tex[r.which[k]][r.source[k]]) * c;
    }
  }

  MatrixX3i F_;
  MatrixX2d UV_;
  std::vector<MatrixX2d> sets_;  // TEXCOORD_n for n >= 1 at index n (empty where no texture samples it)
  Eigen::MatrixXd colors_;  // COLOR_0 (3 columns) for the base colour, else empty
  std::vector<int> face_primitive_;
  std::vector<int> primitive_material_;
  std::vector<char> uv_transformed_;  // per primitive: the loader applied the texture transform
  std::vector<MaterialRule> materials_;
  MaterialRule default_;
  double texels_per_area_ = 0;
  double texelsPerArea() const override { return texels_per_area_; }
};

// obj[key] as an int: `absent` when there is none; false when it is not an integer.
bool intOf(json const& obj, char const* key, int absent, int* out) {
  *out = absent;
  auto it = obj.find(key);
  if (it == obj.end()) return true;
  if (!it->is_number_integer()) return false;
  if (it->is_number_unsigned() ? it->get<uint64_t>() > 1'000'000u
                               : (it->get<int64_t>() < -1'000'000 || it->get<int64_t>() > 1'000'000))
    return false;
  *out = static_cast<int>(it->get<int64_t>());
  return true;
}

// out[0..n) = obj[key] when it is n finite numbers (one number for n = 1); untouched when absent;
// false when present but malformed.
bool numbersOf(json const& obj, char const* key, size_t n, double* out) {
  auto it = obj.find(key);
  if (it == obj.end()) return true;
  if (n == 1 && it->is_number()) {
    out[0] = it->get<double>();
    return std::isfinite(out[0]);
  }
  if (!it->is_array() || it->size() != n) return false;
  for (size_t i = 0; i < n; ++i) {
    if (!(*it)[i].is_number() || !std::isfinite((*it)[i].get<double>())) return false;
    out[i] = (*it)[i].get<double>();
  }
  return true;
}

// The file's materials, textures and samplers, and the images decoded so far (each once per
// transfer function), within a budget of pixels.
struct Reader {
  LoadedMesh const& mesh;
  json materials, textures, samplers;
  std::map<std::pair<int, bool>, std::shared_ptr<LinearImage const>> decoded;
  int64_t pixels = 0, max_pixels = 0;

  // The textureInfo `info` (under `where`), its image sRGB-decoded or not.
  Result<TextureRef> texture(json const& info, std::string const& slot, std::string const& where, bool srgb) {
    TextureRef ref;
    int t = -1;
    if (!info.is_object() || !intOf(info, "index", -1, &t) || t < 0)
      return invalidArgument(where + ": " + slot + " has no texture index");
    std::string const tw = where + " " + slot + " (texture " + std::to_string(t) + ")";
    int tex_coord = 0;
    if (!intOf(info, "texCoord", 0, &tex_coord)) return invalidArgument(tw + ": texCoord is not an integer");
    json const* ext = nullptr;
    if (auto x = info.find("extensions"); x != info.end() && x->is_object())
      if (auto k = x->find("KHR_texture_transform"); k != x->end() && k->is_object()) ext = &*k;
    if (ext) {
      double offset[2] = {0, 0}, scale[2] = {1, 1}, rotation = 0;
      if (!numbersOf(*ext, "offset", 2, offset) || !numbersOf(*ext, "scale", 2, scale) ||
          !numbersOf(*ext, "rotation", 1, &rotation))
        return invalidArgument(tw + ": KHR_texture_transform is not finite numbers");
      ref.transform = textureTransformMatrix({offset[0], offset[1]}, rotation, {scale[0], scale[1]});
      if (!intOf(*ext, "texCoord", tex_coord, &tex_coord))
        return invalidArgument(tw + ": KHR_texture_transform texCoord is not an integer");
    }
    if (tex_coord < 0 || tex_coord > 99) return invalidArgument(tw + ": texCoord " + std::to_string(tex_coord) + " is not a UV set");
    if (tex_coord > 0) {
      auto set = mesh.mesh.attributes.find("TEXCOORD_" + std::to_string(tex_coord));
      if (set == mesh.mesh.attributes.end() || set->second.cols() != 2)
        return invalidArgument(tw + ": samples TEXCOORD_" + std::to_string(tex_coord) + ", which the mesh does not have");
    }
    ref.set = tex_coord;
    if (t >= static_cast<int>(textures.size()) || !textures[size_t(t)].is_object())
      return invalidArgument(tw + ": no such texture");
    json const& tex = textures[size_t(t)];
    int source = -1;
    if (!intOf(tex, "source", -1, &source) || source < 0)
      return invalidArgument(tw + ": no PNG or JPEG source (a texture extension such as KTX2 or WebP is not read)");
    if (source >= static_cast<int>(mesh.images.size()))
      return invalidArgument(tw + ": image " + std::to_string(source) + " does not exist");
    if (mesh.images[size_t(source)].bytes.empty())
      return invalidArgument(tw + ": image " + std::to_string(source) + " was not loaded (GltfLoadOptions::load_images)");
    int s = -1;
    if (!intOf(tex, "sampler", -1, &s)) return invalidArgument(tw + ": sampler is not an index");
    if (s >= 0) {
      if (s >= static_cast<int>(samplers.size()) || !samplers[size_t(s)].is_object())
        return invalidArgument(tw + ": sampler " + std::to_string(s) + " does not exist");
      if (!intOf(samplers[size_t(s)], "wrapS", kRepeat, &ref.wrap_s) || !intOf(samplers[size_t(s)], "wrapT", kRepeat, &ref.wrap_t))
        return invalidArgument(tw + ": sampler " + std::to_string(s) + ": wrap mode is not an integer");
      for (int w : {ref.wrap_s, ref.wrap_t})
        if (w != kRepeat && w != kClamp && w != kMirrored) return invalidArgument(tw + ": unknown wrap mode " + std::to_string(w));
    }
    auto cached = decoded.find({source, srgb});
    if (cached == decoded.end()) {
      int64_t const left = std::max<int64_t>(max_pixels - pixels, 0);
      Result<Image> img = decodeTextureImage(mesh.images[size_t(source)].bytes, left);
      if (!img && img.status().code() == StatusCode::kResourceExhausted)
        return resourceExhausted(tw + ": image " + std::to_string(source) + ": the source's textures exceed " +
                                 std::to_string(max_pixels) + " pixels together (" + img.status().message() + ")");
      if (!img) return Status(img.status().code(), tw + ": image " + std::to_string(source) + ": " + img.status().message());
      pixels += int64_t(img->width) * img->height;
      auto linear = std::make_shared<LinearImage>();
      linear->width = img->width;
      linear->height = img->height;
      linear->rgb.resize(size_t(img->width) * size_t(img->height) * 3);
      for (int j = 0; j < img->height; ++j)
        for (int i = 0; i < img->width; ++i)
          for (int k = 0; k < 3; ++k) {
            double const c = img->at(i, j, k);
            linear->rgb[(size_t(j) * size_t(img->width) + size_t(i)) * 3 + size_t(k)] =
                srgb ? srgbToLinear(c) : static_cast<float>(c);
          }
      cached = decoded.emplace(std::make_pair(source, srgb), std::move(linear)).first;
    }
    ref.image = cached->second;
    return ref;
  }

  // The rule of material `index` for `kind` (with normal_map: the normalTexture, as tangent-space
  // components).
  Result<MaterialRule> rule(int index, SignalKind kind, bool normal_map = false) {
    MaterialRule r;
    std::string const where = "material " + std::to_string(index);
    json const& m = materials[size_t(index)];
    if (!m.is_object()) return r;
    json const empty = json::object();
    auto pbr_it = m.find("pbrMetallicRoughness");
    json const& pbr = pbr_it != m.end() && pbr_it->is_object() ? *pbr_it : empty;
    auto use = [&](int slot, json const& parent, char const* key, bool srgb) -> Status {
      auto it = parent.find(key);
      if (it == parent.end()) return Status::ok();
      Result<TextureRef> t = texture(*it, key, where, srgb);
      if (!t) return t.status();
      r.textures[slot] = std::move(t).value();
      r.has[slot] = true;
      return Status::ok();
    };
    if (normal_map) {
      // glTF: m = normalize((2·texel − 1) · (scale, scale, 1)), linear; (0, 0, 1) without a texture.
      double scale = 1;
      if (auto t = m.find("normalTexture"); t != m.end() && t->is_object() && !numbersOf(*t, "scale", 1, &scale))
        return invalidArgument(where + ": normalTexture scale is not a number");
      if (Status s = use(0, m, "normalTexture", false); !s) return s;
      if (r.has[0]) {
        for (int k = 0; k < 3; ++k) {
          double const sk = k < 2 ? scale : 1;
          r.scale[k] = 2 * sk;
          r.offset[k] = -sk;
        }
      } else {
        r.scale[0] = r.scale[1] = r.scale[2] = 0;
        r.offset[2] = 1;
      }
      return r;
    }
    switch (kind) {
      case SignalKind::kBaseColor: {
        double factor[4] = {1, 1, 1, 1};
        if (!numbersOf(pbr, "baseColorFactor", 4, factor))
          return invalidArgument(where + ": baseColorFactor is not 4 finite numbers");
        std::copy(factor, factor + 3, r.scale);
        if (Status s = use(0, pbr, "baseColorTexture", true); !s) return s;
        break;
      }
      case SignalKind::kEmissive: {
        // glTF's default emissiveFactor is black; KHR_materials_emissive_strength scales it.
        double factor[3] = {0, 0, 0}, strength = 1;
        if (!numbersOf(m, "emissiveFactor", 3, factor))
          return invalidArgument(where + ": emissiveFactor is not 3 finite numbers");
        if (auto x = m.find("extensions"); x != m.end() && x->is_object())
          if (auto e = x->find("KHR_materials_emissive_strength"); e != x->end() && e->is_object())
            if (!numbersOf(*e, "emissiveStrength", 1, &strength) || strength < 0)
              return invalidArgument(where + ": KHR_materials_emissive_strength is not a number >= 0");
        for (int k = 0; k < 3; ++k) r.scale[k] = factor[k] * strength;
        if (Status s = use(0, m, "emissiveTexture", true); !s) return s;
        break;
      }
      case SignalKind::kOrm: {
        // R: occlusion 1 + strength · (texture.r − 1); G: roughnessFactor · texture.g; B:
        // metallicFactor · texture.b (the metallic-roughness texture); factors 1 when absent.
        double strength = 1, roughness = 1, metallic = 1;
        if (auto o = m.find("occlusionTexture"); o != m.end() && o->is_object() && !numbersOf(*o, "strength", 1, &strength))
          return invalidArgument(where + ": occlusionTexture strength is not a number");
        if (!numbersOf(pbr, "roughnessFactor", 1, &roughness) || !numbersOf(pbr, "metallicFactor", 1, &metallic))
          return invalidArgument(where + ": roughnessFactor / metallicFactor is not a number");
        if (Status s = use(0, m, "occlusionTexture", false); !s) return s;
        if (Status s = use(1, pbr, "metallicRoughnessTexture", false); !s) return s;
        r.which[0] = 0, r.source[0] = 0, r.offset[0] = r.has[0] ? 1 - strength : 0, r.scale[0] = r.has[0] ? strength : 1;
        r.which[1] = 1, r.source[1] = 1, r.scale[1] = roughness;
        r.which[2] = 1, r.source[2] = 2, r.scale[2] = metallic;
        break;
      }
      default:
        return internalError("not a material signal");
    }
    return r;
  }
};

// A normal map's object-space normal: the tangent-space m of `tangent` (a MaterialValues of
// normalTexture rules) through the frame a renderer rebuilds at the point from `framed`'s NORMAL and
// TANGENT (mesh/tangents.h renderedFrame, three.js's rule), normalized.
class NormalMapValues final : public SurfaceValues {
 public:
  NormalMapValues(std::shared_ptr<SurfaceValues const> tangent, Mesh framed)
      : tangent_(std::move(tangent)), framed_(std::move(framed)), frames_(framed_) {}
  NormalMapValues(NormalMapValues const&) = delete;
  NormalMapValues& operator=(NormalMapValues const&) = delete;
  int channels() const override { return 3; }
  double texelsPerArea() const override { return tangent_->texelsPerArea(); }
  void at(int face, Eigen::Vector3d const& b, double* out) const override {
    double m[3];
    tangent_->at(face, b, m);
    Eigen::Vector3d const n = tangentToObject(renderedFrame(frames_, face, b), Eigen::Vector3d(m[0], m[1], m[2]));
    for (int k = 0; k < 3; ++k) out[k] = n[k];
  }

 private:
  std::shared_ptr<SurfaceValues const> tangent_;
  Mesh framed_;
  FrameSource frames_;  // framed_'s arrays: not copyable
};

class SurfaceSignal final : public Signal {
 public:
  SurfaceSignal(std::shared_ptr<SurfaceValues const> v, SignalEncoding e) : values_(std::move(v)), encoding_(std::move(e)) {}
  int channels() const override { return values_->channels(); }
  void evaluate(SurfacePoint const& p, double* out) const override { values_->at(p.face, p.bary, out); }
  SignalEncoding encoding() const override { return encoding_; }

 private:
  std::shared_ptr<SurfaceValues const> values_;
  SignalEncoding encoding_;
};

json parseArray(std::string const& text) {
  if (text.empty()) return json::array();
  json j = json::parse(text, nullptr, false);
  return j.is_array() ? j : json::array();
}

}  // namespace

Result<std::shared_ptr<SurfaceValues const>> makeMaterialValues(LoadedMesh const& loaded, SignalSpec const& spec,
                                                                int64_t max_pixels) {
  if (!spec.fromMaterial()) return invalidArgument("signal '" + spec.kindString() + "' is not read from a material");
  Mesh const& mesh = loaded.mesh;
  auto v = std::make_shared<MaterialValues>();
  Reader reader{loaded, parseArray(loaded.materials.materials_json), parseArray(loaded.materials.textures_json),
                parseArray(loaded.materials.samplers_json), {}, 0, max_pixels};
  // Only the materials some primitive uses are read (and their images decoded, each once).
  std::vector<char> used(reader.materials.size(), 0);
  for (GltfPrimitiveSource const& p : loaded.primitives)
    if (p.material >= 0 && p.material < static_cast<int>(used.size())) used[size_t(p.material)] = 1;
  bool any_texture = false;
  bool const normal_map = spec.kind == SignalKind::kNormal && spec.normal_map;
  if (spec.kind == SignalKind::kTexture) {
    // One texture for every face, whatever the materials: textures[spec.texture] at TEXCOORD_0 as
    // stored (no sRGB decoding), its sampler's wrap modes.
    std::string const where = "texture:" + std::to_string(spec.texture);
    Result<TextureRef> t = reader.texture(json{{"index", spec.texture}}, "texture", where, false);
    if (!t) return t.status();
    v->default_.textures[0] = std::move(t).value();
    v->default_.has[0] = true;
    any_texture = true;
    used.assign(used.size(), 0);
    v->materials_.resize(used.size());
  }
  for (size_t i = 0; i < used.size() && spec.kind != SignalKind::kTexture; ++i) {
    if (!used[i]) {
      v->materials_.emplace_back();
      continue;
    }
    Result<MaterialRule> r = reader.rule(static_cast<int>(i), spec.kind, normal_map);
    if (!r) return r.status();
    any_texture |= r->has[0] || r->has[1];
    v->materials_.push_back(std::move(r).value());
  }
  if (normal_map) {
    if (!any_texture)
      return invalidArgument("no material of the mesh has a normalTexture (--signal-kind normal reads its vertex normals)");
    // A primitive without material: no normal map, m = (0, 0, 1).
    v->default_.scale[0] = v->default_.scale[1] = v->default_.scale[2] = 0;
    v->default_.offset[2] = 1;
  }
  // A primitive without material has glTF's default one: white, no emission, ORM (1, 1, 1).
  if (spec.kind == SignalKind::kEmissive) std::fill(v->default_.scale, v->default_.scale + 3, 0.0);
  auto samplesSet0 = [](MaterialRule const& r) {
    return (r.has[0] && r.textures[0].set == 0) || (r.has[1] && r.textures[1].set == 0);
  };
  bool const needs_uv = samplesSet0(v->default_) || std::any_of(v->materials_.begin(), v->materials_.end(), samplesSet0);
  if (needs_uv && !mesh.hasUV())
    return invalidArgument("the material has a texture, but the mesh has no TEXCOORD_0 to sample it at");
  for (GltfPrimitiveSource const& p : loaded.primitives) {
    bool const own = spec.kind != SignalKind::kTexture && p.material >= 0 && p.material < static_cast<int>(used.size());
    v->primitive_material_.push_back(own ? p.material : -1);
    v->uv_transformed_.push_back(!p.texcoord_transform.isIdentity());
  }
  v->F_ = mesh.F;
  if (mesh.hasUV()) v->UV_ = mesh.UV;
  auto setOf = [](MaterialRule const& r) { return std::max(r.has[0] ? r.textures[0].set : 0, r.has[1] ? r.textures[1].set : 0); };
  int max_set = setOf(v->default_);
  for (MaterialRule const& r : v->materials_) max_set = std::max(max_set, setOf(r));
  v->sets_.resize(size_t(max_set) + 1);
  for (int n = 1; n <= max_set; ++n)
    if (auto it = mesh.attributes.find("TEXCOORD_" + std::to_string(n)); it != mesh.attributes.end() && it->second.cols() == 2)
      v->sets_[size_t(n)] = it->second;
  if (spec.kind == SignalKind::kBaseColor)
    if (auto it = mesh.attributes.find("COLOR_0"); it != mesh.attributes.end() && it->second.cols() >= 3)
      v->colors_ = it->second.leftCols(3);
  v->face_primitive_ = mesh.face_primitive;
  // Texel density: per face that reads a texture, its first texture's texels over the face's UV
  // area (after the texture transform) per unit of 3-D area.
  {
    double texels = 0, area = 0;
    for (int f = 0; f < mesh.numFaces(); ++f) {
      int const p = f < static_cast<int>(v->face_primitive_.size()) ? v->face_primitive_[size_t(f)] : -1;
      int const mi = p >= 0 && p < static_cast<int>(v->primitive_material_.size()) ? v->primitive_material_[size_t(p)] : -1;
      MaterialRule const& r = mi >= 0 ? v->materials_[size_t(mi)] : v->default_;
      int const t = r.has[0] ? 0 : r.has[1] ? 1 : -1;
      if (t < 0) continue;
      Eigen::Vector3d const p0 = mesh.V.row(mesh.F(f, 0)), p1 = mesh.V.row(mesh.F(f, 1)), p2 = mesh.V.row(mesh.F(f, 2));
      double const a3 = 0.5 * (p1 - p0).cross(p2 - p0).norm();
      MatrixX2d const& coords = r.textures[t].set == 0 ? v->UV_ : v->sets_[size_t(r.textures[t].set)];
      if (coords.rows() != mesh.numVertices()) continue;
      Eigen::Vector2d const u0 = coords.row(mesh.F(f, 0)), u1 = coords.row(mesh.F(f, 1)), u2 = coords.row(mesh.F(f, 2));
      Eigen::Vector2d const e1 = u1 - u0, e2 = u2 - u0;
      double const transform = r.textures[t].set == 0 && p >= 0 && p < static_cast<int>(v->uv_transformed_.size()) &&
                                       v->uv_transformed_[size_t(p)]
                                   ? 1.0
                                   : std::abs(r.textures[t].transform.topLeftCorner<2, 2>().determinant());
      double const uv_area = 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x()) * transform;
      LinearImage const& img = *r.textures[t].image;
      if (std::isfinite(uv_area) && std::isfinite(a3)) {
        texels += uv_area * double(img.width) * double(img.height);
        area += a3;
      }
    }
    v->texels_per_area_ = area > 0 ? texels / area : 0;
  }
  if (normal_map) {
    // The source's own frames when it has them (NORMAL and TANGENT, as a renderer would use),
    // else computed as sigparam computes a result's (mesh/tangents.h).
    bool const own = mesh.hasAttribute("NORMAL") && mesh.hasAttribute("TANGENT") &&
                     mesh.attributes.at("TANGENT").cols() == 4 && mesh.attributes.at("NORMAL").cols() == 3;
    // Computed frames follow the UV set the normal textures sample (glTF: "the texture coordinates
    // associated with the normal texture"); materials that sample different sets cannot share them.
    int set = -1;
    std::string first;
    for (size_t i = 0; i < v->materials_.size() && !own; ++i) {
      MaterialRule const& r = v->materials_[i];
      if (!r.has[0]) continue;
      if (set >= 0 && r.textures[0].set != set)
        return invalidArgument("normal map frames: the normalTexture of material " + first + " samples TEXCOORD_" +
                               std::to_string(set) + " and that of material " + std::to_string(i) + " TEXCOORD_" +
                               std::to_string(r.textures[0].set) + "; the source's tangent frames (computed, it has no "
                               "TANGENT) follow one UV set");
      if (set < 0) first = std::to_string(i);
      set = r.textures[0].set;
    }
    Result<Mesh> framed = internalError("no frames");
    if (own) {
      framed = mesh;
    } else if (set > 0) {
      if (size_t(set) >= v->sets_.size() || v->sets_[size_t(set)].rows() != mesh.numVertices())
        return invalidArgument("normal map frames: the mesh has no TEXCOORD_" + std::to_string(set) +
                               " for the normalTexture to compute its tangent frames from");
      Mesh frames_from = mesh;
      frames_from.UV = v->sets_[size_t(set)];  // the frames only; the values still sample each set
      framed = withTangentFrames(frames_from);
    } else {
      framed = withTangentFrames(mesh);
    }
    if (!framed) return Status(framed.status().code(), "normal map frames: " + framed.status().message());
    return std::shared_ptr<SurfaceValues const>(
        std::make_shared<NormalMapValues>(std::shared_ptr<SurfaceValues const>(std::move(v)), std::move(framed).value()));
  }
  return std::shared_ptr<SurfaceValues const>(std::move(v));
}

Result<std::shared_ptr<SurfaceValues const>> makeBaseColorValues(LoadedMesh const& loaded, int64_t max_pixels) {
  SignalSpec spec;
  spec.kind = SignalKind::kBaseColor;
  return makeMaterialValues(loaded, spec, max_pixels);
}

std::unique_ptr<Signal> makeSurfaceSignal(std::shared_ptr<SurfaceValues const> values, SignalEncoding encoding) {
  return std::make_unique<SurfaceSignal>(std::move(values), std::move(encoding));
}

}  // namespace sigparam
