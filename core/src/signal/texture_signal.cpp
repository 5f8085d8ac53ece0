// makeBaseColorValues and makeSurfaceSignal (signal/texture_signal.h).
#include "sigparam/signal/texture_signal.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sigparam/image/image.h"
#include "sigparam/image/image_decode.h"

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

// One material's base colour: its factor and, when it has one, its texture in linear values.
struct BaseColor {
  double factor[3] = {1, 1, 1};
  bool textured = false;
  Image linear;  // RGB, sRGB-decoded
  int wrap_s = kRepeat, wrap_t = kRepeat;
  Eigen::Matrix3d transform = Eigen::Matrix3d::Identity();

  void sample(Eigen::Vector2d const& uv, double* rgb) const {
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

class BaseColorValues final : public SurfaceValues {
 public:
  int channels() const override { return 3; }
  void at(int face, Eigen::Vector3d const& b, double* out) const override {
    int const p = face < static_cast<int>(face_primitive_.size()) ? face_primitive_[size_t(face)] : -1;
    int const m = p >= 0 && p < static_cast<int>(primitive_material_.size()) ? primitive_material_[size_t(p)] : -1;
    BaseColor const& bc = m >= 0 ? materials_[size_t(m)] : default_;
    double rgb[3] = {1, 1, 1};
    if (bc.textured) {
      Eigen::Vector2d uv = Eigen::Vector2d::Zero();
      for (int k = 0; k < 3; ++k) uv += b[k] * UV_.row(F_(face, k)).transpose();
      if (!uv_transformed_[size_t(p)]) uv = (bc.transform * Eigen::Vector3d(uv.x(), uv.y(), 1)).head<2>();
      bc.sample(uv, rgb);
    }
    for (int k = 0; k < 3; ++k) {
      double c = 1;
      if (colors_.rows() > 0)
        c = b[0] * colors_(F_(face, 0), k) + b[1] * colors_(F_(face, 1), k) + b[2] * colors_(F_(face, 2), k);
      out[k] = bc.factor[k] * rgb[k] * c;
    }
  }

  MatrixX3i F_;
  MatrixX2d UV_;
  Eigen::MatrixXd colors_;  // COLOR_0 (3 or 4 columns) or empty
  std::vector<int> face_primitive_;
  std::vector<int> primitive_material_;
  std::vector<char> uv_transformed_;  // per primitive: the loader applied the texture transform
  std::vector<BaseColor> materials_;
  BaseColor default_;
};

// obj[key] as an int: `absent` when there is none; false when it is not an integer.
bool intOf(json const& obj, char const* key, int absent, int* out) {
  *out = absent;
  auto it = obj.find(key);
  if (it == obj.end()) return true;
  if (!it->is_number_integer() || it->get<int64_t>() < -1'000'000 || it->get<int64_t>() > 1'000'000) return false;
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
  if (!it->is_array() || it->size() < n) return false;
  for (size_t i = 0; i < n; ++i) {
    if (!(*it)[i].is_number() || !std::isfinite((*it)[i].get<double>())) return false;
    out[i] = (*it)[i].get<double>();
  }
  return true;
}

Result<BaseColor> baseColorOf(LoadedMesh const& mesh, json const& materials, json const& textures, json const& samplers,
                              int index) {
  BaseColor bc;
  std::string const where = "material " + std::to_string(index);
  if (!materials.is_array() || index >= static_cast<int>(materials.size()) || !materials[size_t(index)].is_object())
    return bc;
  json const& m = materials[size_t(index)];
  auto pbr = m.find("pbrMetallicRoughness");
  if (pbr == m.end() || !pbr->is_object()) return bc;
  double factor[4] = {1, 1, 1, 1};
  if (!numbersOf(*pbr, "baseColorFactor", 4, factor))
    return invalidArgument(where + ": baseColorFactor is not 4 finite numbers");
  std::copy(factor, factor + 3, bc.factor);
  auto info = pbr->find("baseColorTexture");
  if (info == pbr->end()) return bc;
  if (!info->is_object() || !info->contains("index") || !(*info)["index"].is_number_integer())
    return invalidArgument(where + ": baseColorTexture has no texture index");
  int const t = (*info)["index"].get<int>();
  std::string const tw = where + " baseColorTexture (texture " + std::to_string(t) + ")";
  int tex_coord = 0;
  if (!intOf(*info, "texCoord", 0, &tex_coord)) return invalidArgument(tw + ": texCoord is not an integer");
  json const* ext = nullptr;
  if (auto x = info->find("extensions"); x != info->end() && x->is_object())
    if (auto k = x->find("KHR_texture_transform"); k != x->end() && k->is_object()) ext = &*k;
  if (ext) {
    double offset[2] = {0, 0}, scale[2] = {1, 1}, rotation = 0;
    if (!numbersOf(*ext, "offset", 2, offset) || !numbersOf(*ext, "scale", 2, scale) ||
        !numbersOf(*ext, "rotation", 1, &rotation))
      return invalidArgument(tw + ": KHR_texture_transform is not finite numbers");
    bc.transform = textureTransformMatrix({offset[0], offset[1]}, rotation, {scale[0], scale[1]});
    if (!intOf(*ext, "texCoord", tex_coord, &tex_coord))
      return invalidArgument(tw + ": KHR_texture_transform texCoord is not an integer");
  }
  if (tex_coord != 0)
    return invalidArgument(tw + ": samples TEXCOORD_" + std::to_string(tex_coord) + "; only TEXCOORD_0 is read");
  if (!textures.is_array() || t < 0 || t >= static_cast<int>(textures.size()) || !textures[size_t(t)].is_object())
    return invalidArgument(tw + ": no such texture");
  json const& tex = textures[size_t(t)];
  if (!tex.contains("source") || !tex["source"].is_number_integer())
    return invalidArgument(tw + ": no PNG or JPEG source (a texture extension such as KTX2 or WebP is not read)");
  int const source = tex["source"].get<int>();
  if (source < 0 || source >= static_cast<int>(mesh.images.size()))
    return invalidArgument(tw + ": image " + std::to_string(source) + " does not exist");
  if (mesh.images[size_t(source)].bytes.empty())
    return invalidArgument(tw + ": image " + std::to_string(source) + " was not loaded (GltfLoadOptions::load_images)");
  Result<Image> img = decodeTextureImage(mesh.images[size_t(source)].bytes);
  if (!img) return Status(img.status().code(), tw + ": image " + std::to_string(source) + ": " + img.status().message());
  if (tex.contains("sampler") && tex["sampler"].is_number_integer()) {
    int const s = tex["sampler"].get<int>();
    if (!samplers.is_array() || s < 0 || s >= static_cast<int>(samplers.size()) || !samplers[size_t(s)].is_object())
      return invalidArgument(tw + ": sampler " + std::to_string(s) + " does not exist");
    if (!intOf(samplers[size_t(s)], "wrapS", kRepeat, &bc.wrap_s) || !intOf(samplers[size_t(s)], "wrapT", kRepeat, &bc.wrap_t))
      return invalidArgument(tw + ": sampler " + std::to_string(s) + ": wrap mode is not an integer");
    for (int w : {bc.wrap_s, bc.wrap_t})
      if (w != kRepeat && w != kClamp && w != kMirrored) return invalidArgument(tw + ": unknown wrap mode " + std::to_string(w));
  }
  bc.textured = true;
  bc.linear = Image(img->width, img->height, 3);
  for (int j = 0; j < img->height; ++j)
    for (int i = 0; i < img->width; ++i)
      for (int k = 0; k < 3; ++k) bc.linear.at(i, j, k) = srgbDecode(img->at(i, j, k));
  return bc;
}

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

Result<std::shared_ptr<SurfaceValues const>> makeBaseColorValues(LoadedMesh const& loaded) {
  Mesh const& mesh = loaded.mesh;
  auto v = std::make_shared<BaseColorValues>();
  json const materials = parseArray(loaded.materials.materials_json);
  json const textures = parseArray(loaded.materials.textures_json);
  json const samplers = parseArray(loaded.materials.samplers_json);
  bool any_texture = false;
  for (size_t i = 0; i < materials.size(); ++i) {
    Result<BaseColor> bc = baseColorOf(loaded, materials, textures, samplers, static_cast<int>(i));
    if (!bc) return bc.status();
    any_texture |= bc->textured;
    v->materials_.push_back(std::move(bc).value());
  }
  if (any_texture && !mesh.hasUV())
    return invalidArgument("the base colour has a texture, but the mesh has no TEXCOORD_0 to sample it at");
  for (GltfPrimitiveSource const& p : loaded.primitives) {
    v->primitive_material_.push_back(p.material >= 0 && p.material < static_cast<int>(materials.size()) ? p.material : -1);
    v->uv_transformed_.push_back(!p.texcoord_transform.isIdentity());
  }
  v->F_ = mesh.F;
  if (mesh.hasUV()) v->UV_ = mesh.UV;
  if (auto it = mesh.attributes.find("COLOR_0"); it != mesh.attributes.end() && it->second.cols() >= 3)
    v->colors_ = it->second.leftCols(3);
  v->face_primitive_ = mesh.face_primitive;
  return std::shared_ptr<SurfaceValues const>(std::move(v));
}

std::unique_ptr<Signal> makeSurfaceSignal(std::shared_ptr<SurfaceValues const> values, SignalEncoding encoding) {
  return std::make_unique<SurfaceSignal>(std::move(values), std::move(encoding));
}

}  // namespace sigparam
