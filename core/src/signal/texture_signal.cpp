// makeBaseColorValues and makeSurfaceSignal (signal/texture_signal.h).
#include "sigparam/signal/texture_signal.h"

#include <algorithm>
#include <cmath>
#include <map>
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

// A texture's texels, sRGB-decoded, RGB, as float (12 B per texel).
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

// One material's base colour: its factor and, when it has one, its texture in linear values.
struct BaseColor {
  double factor[3] = {1, 1, 1};
  bool textured = false;
  std::shared_ptr<LinearImage const> image;  // shared by the materials that use the same image
  int wrap_s = kRepeat, wrap_t = kRepeat;
  Eigen::Matrix3d transform = Eigen::Matrix3d::Identity();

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

// The decoded images, each once (by image index), within a budget of pixels.
struct ImageCache {
  std::map<int, std::shared_ptr<LinearImage const>> decoded;
  int64_t pixels = 0, max_pixels = 0;
};

Result<BaseColor> baseColorOf(LoadedMesh const& mesh, json const& materials, json const& textures, json const& samplers,
                              int index, ImageCache& cache) {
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
  int t = -1;
  if (!info->is_object() || !intOf(*info, "index", -1, &t) || t < 0)
    return invalidArgument(where + ": baseColorTexture has no texture index");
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
  int source = -1;
  if (!intOf(tex, "source", -1, &source) || source < 0)
    return invalidArgument(tw + ": no PNG or JPEG source (a texture extension such as KTX2 or WebP is not read)");
  if (source < 0 || source >= static_cast<int>(mesh.images.size()))
    return invalidArgument(tw + ": image " + std::to_string(source) + " does not exist");
  if (mesh.images[size_t(source)].bytes.empty())
    return invalidArgument(tw + ": image " + std::to_string(source) + " was not loaded (GltfLoadOptions::load_images)");
  int s = -1;
  if (!intOf(tex, "sampler", -1, &s)) return invalidArgument(tw + ": sampler is not an index");
  if (s >= 0) {
    if (!samplers.is_array() || s < 0 || s >= static_cast<int>(samplers.size()) || !samplers[size_t(s)].is_object())
      return invalidArgument(tw + ": sampler " + std::to_string(s) + " does not exist");
    if (!intOf(samplers[size_t(s)], "wrapS", kRepeat, &bc.wrap_s) || !intOf(samplers[size_t(s)], "wrapT", kRepeat, &bc.wrap_t))
      return invalidArgument(tw + ": sampler " + std::to_string(s) + ": wrap mode is not an integer");
    for (int w : {bc.wrap_s, bc.wrap_t})
      if (w != kRepeat && w != kClamp && w != kMirrored) return invalidArgument(tw + ": unknown wrap mode " + std::to_string(w));
  }
  auto cached = cache.decoded.find(source);
  if (cached == cache.decoded.end()) {
    int64_t const left = std::max<int64_t>(cache.max_pixels - cache.pixels, 0);
    Result<Image> img = decodeTextureImage(mesh.images[size_t(source)].bytes, left);
    if (!img && img.status().code() == StatusCode::kResourceExhausted)
      return resourceExhausted(tw + ": image " + std::to_string(source) + ": the source's textures exceed " +
                               std::to_string(cache.max_pixels) + " pixels together (" + img.status().message() + ")");
    if (!img) return Status(img.status().code(), tw + ": image " + std::to_string(source) + ": " + img.status().message());
    cache.pixels += int64_t(img->width) * img->height;
    auto linear = std::make_shared<LinearImage>();
    linear->width = img->width;
    linear->height = img->height;
    linear->rgb.resize(size_t(img->width) * size_t(img->height) * 3);
    for (int j = 0; j < img->height; ++j)
      for (int i = 0; i < img->width; ++i)
        for (int k = 0; k < 3; ++k)
          linear->rgb[(size_t(j) * size_t(img->width) + size_t(i)) * 3 + size_t(k)] = srgbToLinear(img->at(i, j, k));
    cached = cache.decoded.emplace(source, std::move(linear)).first;
  }
  bc.textured = true;
  bc.image = cached->second;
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

Result<std::shared_ptr<SurfaceValues const>> makeBaseColorValues(LoadedMesh const& loaded, int64_t max_pixels) {
  Mesh const& mesh = loaded.mesh;
  auto v = std::make_shared<BaseColorValues>();
  json const materials = parseArray(loaded.materials.materials_json);
  json const textures = parseArray(loaded.materials.textures_json);
  json const samplers = parseArray(loaded.materials.samplers_json);
  // Only the materials some primitive uses are read (and their images decoded, each once).
  std::vector<char> used(materials.size(), 0);
  for (GltfPrimitiveSource const& p : loaded.primitives)
    if (p.material >= 0 && p.material < static_cast<int>(materials.size())) used[size_t(p.material)] = 1;
  ImageCache cache;
  cache.max_pixels = max_pixels;
  bool any_texture = false;
  for (size_t i = 0; i < materials.size(); ++i) {
    if (!used[i]) {
      v->materials_.emplace_back();
      continue;
    }
    Result<BaseColor> bc = baseColorOf(loaded, materials, textures, samplers, static_cast<int>(i), cache);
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
