// signal/texture_signal.h: glTF's base colour read from a source's material. An analytic 16-bit
// image, sampled by an independent bilinear lookup here, against what the shot reads; the sampler's
// wrap modes, KHR_texture_transform, baseColorFactor and COLOR_0; JPEG images; the errors.
#include "sigparam/signal/texture_signal.h"

#include <gtest/gtest.h>
#include <stb/stb_image_write.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "core/signal/test_meshes.h"
#include "sigparam/image/image_decode.h"
#include "sigparam/image/png_io.h"
#include "sigparam/signal/normal_shooting.h"

namespace sigparam {
namespace {

using nlohmann::json;

constexpr int kW = 16, kH = 8;

// Channel k of texel (i, j) of the analytic image, as stored at 16 bits.
double stored(int i, int j, int k) { return std::round(65535.0 * ((i * 7 + j * 3 + k * 5) % 17) / 16.0) / 65535.0; }

std::string analyticPng() {
  Image img(kW, kH, 3);
  for (int j = 0; j < kH; ++j)
    for (int i = 0; i < kW; ++i)
      for (int k = 0; k < 3; ++k) img.at(i, j, k) = stored(i, j, k);
  return *encodePng(img, 16);
}

double decode(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

// Written out without sigparam's sampler: texel centres at (i + 0.5)/W, REPEAT or CLAMP_TO_EDGE
// (or MIRRORED_REPEAT), each texel sRGB-decoded, then bilinear.
double expectedTexture(double u, double v, int k, int wrap, bool srgb = true) {
  auto index = [wrap](int i, int n) {
    if (wrap == 33071) return std::min(std::max(i, 0), n - 1);
    if (wrap == 33648) {
      int m = ((i % (2 * n)) + 2 * n) % (2 * n);
      return m < n ? m : 2 * n - 1 - m;
    }
    return ((i % n) + n) % n;
  };
  double const x = u * kW - 0.5, y = v * kH - 0.5;
  int const i = static_cast<int>(std::floor(x)), j = static_cast<int>(std::floor(y));
  double const a = x - i, b = y - j;
  auto t = [&](int di, int dj) {
    double const c = stored(index(i + di, kW), index(j + dj, kH), k);
    return srgb ? decode(c) : c;
  };
  return (1 - b) * ((1 - a) * t(0, 0) + a * t(1, 0)) + b * ((1 - a) * t(0, 1) + a * t(1, 1));
}

// The plane z = 0.01 over [0, 1]², UV = (1.5x − 0.25, 1.5y − 0.25) (beyond [0, 1]: the wrap mode
// matters), COLOR_0 = (1, 0.8, 0.5 + 0.5x), one primitive with material 0.
LoadedMesh texturedPlane(json const& material, int wrap) {
  LoadedMesh m;
  m.mesh = test::gridMesh(6, 6, 0, 1, 0, 1, true, 0, 0.01);
  int const nv = m.mesh.numVertices();
  m.mesh.UV.resize(nv, 2);
  Eigen::MatrixXd color(nv, 3);
  for (int v = 0; v < nv; ++v) {
    m.mesh.UV.row(v) << 1.5 * m.mesh.V(v, 0) - 0.25, 1.5 * m.mesh.V(v, 1) - 0.25;
    color.row(v) << 1, 0.8, 0.5 + 0.5 * m.mesh.V(v, 0);
  }
  m.mesh.attributes["COLOR_0"] = color;
  m.mesh.face_primitive.assign(size_t(m.mesh.numFaces()), 0);
  GltfPrimitiveSource p;
  p.mesh = 0;
  p.primitive = 0;
  p.material = 0;
  m.primitives = {p};
  m.materials.materials_json = json::array({material}).dump();
  m.materials.textures_json = R"([{"source": 0, "sampler": 0}])";
  m.materials.samplers_json = json::array({{{"wrapS", wrap}, {"wrapT", wrap}}}).dump();
  m.images.push_back({"", "image/png", analyticPng()});
  return m;
}

TEST(TextureSignal, TheShotReadsTheAnalyticImageAtTheShotUv) {
  double const factor[3] = {0.5, 1.0, 0.75};
  Eigen::Vector2d const offset(0.1, -0.2), scale(1.25, 0.8);
  double const rotation = 0.3;
  json transform = {{"offset", {offset.x(), offset.y()}}, {"rotation", rotation}, {"scale", {scale.x(), scale.y()}}};
  json material;
  material["pbrMetallicRoughness"]["baseColorFactor"] = {factor[0], factor[1], factor[2], 1.0};
  material["pbrMetallicRoughness"]["baseColorTexture"]["index"] = 0;
  material["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"] = transform;
  for (int wrap : {10497, 33071, 33648}) {
    LoadedMesh const high = texturedPlane(material, wrap);
    auto values = makeBaseColorValues(high);
    ASSERT_TRUE(values.isOk()) << values.status().toString();
    Mesh const target = test::gridMesh(3, 3, 0, 1, 0, 1, false);
    auto shot = makeShotSignal(target, high.mesh, *values, {"basecolor", {0, 0, 0}, {1, 1, 1}, true});
    ASSERT_TRUE(shot.isOk()) << shot.status().toString();
    double const c = std::cos(rotation), s = std::sin(rotation);
    double worst = 0;
    for (auto const& sp : test::randomPoints(target, 2000, 11)) {
      Eigen::Vector3d const p = test::pointOf(target, sp);
      // The hit is straight above p; its UV, then KHR_texture_transform's T·R·S.
      double const u0 = 1.5 * p.x() - 0.25, v0 = 1.5 * p.y() - 0.25;
      double const su = scale.x() * u0, sv = scale.y() * v0;
      double const u = c * su - s * sv + offset.x(), v = s * su + c * sv + offset.y();
      double const colour[3] = {1, 0.8, 0.5 + 0.5 * p.x()};
      double out[3];
      (*shot)->evaluate(sp, out);
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(out[k] - factor[k] * expectedTexture(u, v, k, wrap) * colour[k]));
    }
    EXPECT_LT(worst, 1e-6) << "wrap " << wrap;
  }
}

TEST(TextureSignal, TheKindIsReadFromTheMaterialNotAVertexAttribute) {
  auto spec = parseSignalSpec("basecolor");
  ASSERT_TRUE(spec.isOk());
  EXPECT_EQ(spec->kind, SignalKind::kBaseColor);
  EXPECT_EQ(spec->kindString(), "basecolor");
  EXPECT_TRUE(spec->fromMaterial());
  EXPECT_FALSE(parseSignalSpec("color")->fromMaterial());
  EXPECT_EQ(parseSignalSpec("basecolor", "X").status().code(), StatusCode::kInvalidArgument);
  auto check = checkSignalSource(*spec, test::gridMesh(2, 2, 0, 1, 0, 1, false), "high-resolution mesh");
  ASSERT_FALSE(check.isOk());
  EXPECT_NE(check.status().message().find("material"), std::string::npos) << check.status().message();
  SignalEncoding const enc = defaultEncoding(*spec, 3);
  EXPECT_EQ(enc.kind, "basecolor");
  EXPECT_EQ(enc.lo, std::vector<double>(3, 0.0));
}

// A textureInfo's texCoord names the UV set: texCoord 1 samples TEXCOORD_1 (here another mapping
// of the plane, (0.5x + 0.2, 0.5y + 0.1), through the textureInfo's KHR_texture_transform); a set
// the mesh does not have is refused by name.
TEST(TextureSignal, ATextureInfosTexCoordPicksTheUvSet) {
  json material;
  material["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}, {"texCoord", 1}};
  material["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"] = {{"offset", {0.05, 0.0}}};
  LoadedMesh high = texturedPlane(material, 33071);
  auto missing = makeBaseColorValues(high);
  EXPECT_EQ(missing.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing.status().message().find("TEXCOORD_1"), std::string::npos) << missing.status().message();
  Eigen::MatrixXd second(high.mesh.numVertices(), 2);
  for (int v = 0; v < high.mesh.numVertices(); ++v) second.row(v) << 0.5 * high.mesh.V(v, 0) + 0.2, 0.5 * high.mesh.V(v, 1) + 0.1;
  high.mesh.attributes["TEXCOORD_1"] = second;
  auto values = makeBaseColorValues(high);
  ASSERT_TRUE(values.isOk()) << values.status().toString();
  double worst = 0;
  for (auto const& sp : test::randomPoints(high.mesh, 2000, 8)) {
    Eigen::Vector3d const p = test::pointOf(high.mesh, sp);
    double const colour[3] = {1, 0.8, 0.5 + 0.5 * p.x()};
    double out[3];
    (*values)->at(sp.face, sp.bary, out);
    for (int k = 0; k < 3; ++k)
      worst = std::max(worst, std::abs(out[k] - expectedTexture(0.5 * p.x() + 0.25, 0.5 * p.y() + 0.1, k, 33071) * colour[k]));
  }
  EXPECT_LT(worst, 1e-6);
}

// normalmap: the material's tangent-space normalTexture through the mesh's frames. On the plane
// z = 0.01 with UV = (1.5x − 0.25, 1.5y − 0.25) the computed frame is T = +x, B = −y (glTF's v grows
// downward), N = +z, so a texel m gives the object-space normalize(s·m.x, −s·m.y, m.z) with
// m = 2c − 1 and s the normalTexture's scale; the texels are those of the analytic image (linear,
// not sRGB-decoded), bilinear with CLAMP_TO_EDGE.
TEST(TextureSignal, ANormalMapBecomesObjectSpaceNormalsThroughTheFrames) {
  auto spec = parseSignalSpec("normalmap");
  ASSERT_TRUE(spec.isOk()) << spec.status().toString();
  EXPECT_EQ(spec->kind, SignalKind::kNormal);
  EXPECT_TRUE(spec->normal_map);
  EXPECT_TRUE(spec->fromMaterial());
  EXPECT_EQ(spec->kindString(), "normalmap");
  EXPECT_EQ(defaultEncoding(*spec, 3).lo, std::vector<double>(3, -1.0));
  double const scale = 0.7;
  json material = {{"normalTexture", {{"index", 0}, {"scale", scale}}}};
  LoadedMesh const high = texturedPlane(material, 33071);
  auto values = makeMaterialValues(high, *spec);
  ASSERT_TRUE(values.isOk()) << values.status().toString();
  double worst = 0;
  for (auto const& sp : test::randomPoints(high.mesh, 2000, 5)) {
    Eigen::Vector3d const p = test::pointOf(high.mesh, sp);
    double const u = 1.5 * p.x() - 0.25, v = 1.5 * p.y() - 0.25;
    Eigen::Vector3d m;
    for (int k = 0; k < 3; ++k) m[k] = 2 * expectedTexture(u, v, k, 33071, false) - 1;
    Eigen::Vector3d const expected = Eigen::Vector3d(scale * m.x(), -scale * m.y(), m.z()).normalized();
    double out[3];
    (*values)->at(sp.face, sp.bary, out);
    worst = std::max(worst, (Eigen::Vector3d(out[0], out[1], out[2]) - expected).norm());
  }
  EXPECT_LT(worst, 1e-5);  // the frame's float32 rounding
  // A normalTexture on TEXCOORD_1 (TEXCOORD_0 another, rotated layout): the computed frames follow
  // the set it samples, so the normals are the same as above.
  json on_set1 = {{"normalTexture", {{"index", 0}, {"scale", scale}, {"texCoord", 1}}}};
  LoadedMesh second = texturedPlane(on_set1, 33071);
  second.mesh.attributes["TEXCOORD_1"] = second.mesh.UV;
  for (int v = 0; v < second.mesh.numVertices(); ++v)
    second.mesh.UV.row(v) << second.mesh.V(v, 1), 1 - second.mesh.V(v, 0);  // 90° turned
  auto from_set1 = makeMaterialValues(second, *spec);
  ASSERT_TRUE(from_set1.isOk()) << from_set1.status().toString();
  double apart = 0;
  for (auto const& sp : test::randomPoints(high.mesh, 500, 9)) {
    double a[3], b[3];
    (*values)->at(sp.face, sp.bary, a);
    (*from_set1)->at(sp.face, sp.bary, b);
    for (int k = 0; k < 3; ++k) apart = std::max(apart, std::abs(a[k] - b[k]));
  }
  EXPECT_LT(apart, 1e-6);
  // Without a normalTexture in any material there is no map to read.
  auto none = makeMaterialValues(texturedPlane(json::object(), 33071), *spec);
  EXPECT_EQ(none.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(none.status().message().find("normalTexture"), std::string::npos) << none.status().message();
}

// texture:INDEX: one texture of the file, whatever the materials, its stored values (no sRGB
// decoding, no factor, no COLOR_0) at TEXCOORD_0 with its sampler's wrap mode.
TEST(TextureSignal, ATextureByIndexIsReadAsStored) {
  auto spec = parseSignalSpec("texture:0");
  ASSERT_TRUE(spec.isOk()) << spec.status().toString();
  EXPECT_EQ(spec->kind, SignalKind::kTexture);
  EXPECT_EQ(spec->kindString(), "texture:0");
  EXPECT_TRUE(spec->fromMaterial());
  for (char const* bad : {"texture:", "texture:x", "texture:-1", "texture:1234567"})
    EXPECT_EQ(parseSignalSpec(bad).status().code(), StatusCode::kInvalidArgument) << bad;
  json material;
  material["pbrMetallicRoughness"]["baseColorFactor"] = {0.5, 0.5, 0.5, 1.0};  // ignored
  LoadedMesh const high = texturedPlane(material, 10497);
  auto values = makeMaterialValues(high, *spec);
  ASSERT_TRUE(values.isOk()) << values.status().toString();
  double worst = 0;
  for (auto const& sp : test::randomPoints(high.mesh, 2000, 6)) {
    Eigen::Vector3d const p = test::pointOf(high.mesh, sp);
    double out[3];
    (*values)->at(sp.face, sp.bary, out);
    for (int k = 0; k < 3; ++k)
      worst = std::max(worst, std::abs(out[k] - expectedTexture(1.5 * p.x() - 0.25, 1.5 * p.y() - 0.25, k, 10497, false)));
  }
  EXPECT_LT(worst, 1e-6);
  auto missing = makeMaterialValues(high, *parseSignalSpec("texture:3"));
  EXPECT_EQ(missing.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing.status().message().find("texture:3"), std::string::npos) << missing.status().message();
}

// emissive and orm read the same image as emission (sRGB) and as occlusion / metallic-roughness
// (linear), with glTF's factors.
TEST(TextureSignal, EmissiveAndOrmFollowGltfsFormulas) {
  json emissive;
  emissive["emissiveFactor"] = {0.5, 1.0, 0.25};
  emissive["emissiveTexture"]["index"] = 0;
  emissive["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] = 2.0;
  json orm;
  orm["occlusionTexture"] = {{"index", 0}, {"strength", 0.5}};
  orm["pbrMetallicRoughness"] = {{"metallicRoughnessTexture", {{"index", 0}}}, {"roughnessFactor", 0.8}, {"metallicFactor", 0.6}};
  Mesh const target = test::gridMesh(3, 3, 0, 1, 0, 1, false);
  auto const points = test::randomPoints(target, 500, 4);
  for (char const* kind : {"emissive", "orm"}) {
    LoadedMesh const high = texturedPlane(std::string(kind) == "emissive" ? emissive : orm, 10497);
    SignalSpec const spec = *parseSignalSpec(kind);
    auto values = makeMaterialValues(high, spec);
    ASSERT_TRUE(values.isOk()) << kind << ": " << values.status().toString();
    auto shot = makeShotSignal(target, high.mesh, *values, defaultEncoding(spec, 3));
    ASSERT_TRUE(shot.isOk());
    double worst = 0;
    for (auto const& sp : points) {
      Eigen::Vector3d const p = test::pointOf(target, sp);
      double const u = 1.5 * p.x() - 0.25, v = 1.5 * p.y() - 0.25;
      double want[3];
      if (std::string(kind) == "emissive") {
        double const f[3] = {0.5, 1.0, 0.25};
        for (int k = 0; k < 3; ++k) want[k] = 2.0 * f[k] * expectedTexture(u, v, k, 10497);  // no COLOR_0
      } else {
        want[0] = 1 + 0.5 * (expectedTexture(u, v, 0, 10497, false) - 1);
        want[1] = 0.8 * expectedTexture(u, v, 1, 10497, false);
        want[2] = 0.6 * expectedTexture(u, v, 2, 10497, false);
      }
      double out[3];
      (*shot)->evaluate(sp, out);
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(out[k] - want[k]));
    }
    EXPECT_LT(worst, 1e-6) << kind;
  }
  // Without a material: no emission, ORM (1, 1, 1).
  LoadedMesh bare = texturedPlane(json::object(), 10497);
  bare.primitives[0].material = -1;
  double out[3];
  makeSurfaceSignal(*makeMaterialValues(bare, *parseSignalSpec("emissive")), {})->evaluate({0, {0.3, 0.3, 0.4}}, out);
  EXPECT_EQ(out[0] + out[1] + out[2], 0.0);
  makeSurfaceSignal(*makeMaterialValues(bare, *parseSignalSpec("orm")), {})->evaluate({0, {0.3, 0.3, 0.4}}, out);
  EXPECT_EQ(out[0] * out[1] * out[2], 1.0);
  EXPECT_EQ(makeMaterialValues(bare, *parseSignalSpec("color")).status().code(), StatusCode::kInvalidArgument);
}

TEST(TextureSignal, OwnSurfaceSignalAndAMaterialWithoutTexture) {
  LoadedMesh plain = texturedPlane({{"pbrMetallicRoughness", {{"baseColorFactor", {0.2, 0.4, 0.6, 1.0}}}}}, 10497);
  plain.mesh.attributes.erase("COLOR_0");
  auto values = makeBaseColorValues(plain);
  ASSERT_TRUE(values.isOk()) << values.status().toString();
  auto own = makeSurfaceSignal(*values, {"basecolor", {0}, {1}, true});
  double out[3];
  own->evaluate({3, {0.2, 0.3, 0.5}}, out);
  EXPECT_DOUBLE_EQ(out[0], 0.2);
  EXPECT_DOUBLE_EQ(out[1], 0.4);
  EXPECT_DOUBLE_EQ(out[2], 0.6);
  EXPECT_EQ(own->channels(), 3);
}

TEST(TextureSignal, JpegImagesDecode) {
  std::vector<unsigned char> rgb(32 * 32 * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<unsigned char>(i % 3 == 0 ? 200 : 60);
  std::string jpeg;
  stbi_write_jpg_to_func([](void* ctx, void* data, int size) { static_cast<std::string*>(ctx)->append(static_cast<char*>(data), size); },
                         &jpeg, 32, 32, 3, rgb.data(), 95);
  auto img = decodeTextureImage(jpeg);
  ASSERT_TRUE(img.isOk()) << img.status().toString();
  EXPECT_EQ(img->width, 32);
  EXPECT_EQ(img->channels, 3);
  EXPECT_NEAR(img->at(10, 10, 0), 200 / 255.0, 4 / 255.0);
  EXPECT_NEAR(img->at(10, 10, 1), 60 / 255.0, 4 / 255.0);
  EXPECT_EQ(decodeTextureImage(jpeg.substr(0, 40)).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(decodeTextureImage("GIF89a....").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(decodeTextureImage(jpeg, 100).status().code(), StatusCode::kResourceExhausted);
  // Malformed Huffman data on which stb_image's decoder asserted (fuzz_image, 2026-12-24): the
  // fuzzer's seed itself, which must get an answer, not an abort.
  std::ifstream seed(std::string(SIGPARAM_TEST_DATA_DIR) + "/../fuzz/seeds/image-stb-huffman-assert.jpg",
                     std::ios::binary);
  std::string const bad((std::istreambuf_iterator<char>(seed)), std::istreambuf_iterator<char>());
  ASSERT_EQ(bad.size(), 132u);
  ASSERT_EQ(imageMimeType(bad), "image/jpeg");
  Result<Image> const decoded = decodeTextureImage(bad);
  EXPECT_TRUE(decoded.isOk() || decoded.status().code() == StatusCode::kInvalidArgument) << decoded.status().toString();
}

TEST(TextureSignal, ErrorsNameTheMaterialAndTexture) {
  auto error = [](LoadedMesh const& m) {
    auto v = makeBaseColorValues(m);
    EXPECT_FALSE(v.isOk());
    return v.isOk() ? std::string() : v.status().message();
  };
  json const textured = {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}};
  LoadedMesh m = texturedPlane({{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}, {"texCoord", 1}}}}}}, 10497);
  EXPECT_NE(error(m).find("TEXCOORD_1"), std::string::npos);
  m = texturedPlane(textured, 10497);
  m.images[0].bytes = "not an image";
  EXPECT_NE(error(m).find("material 0 baseColorTexture (texture 0): image 0"), std::string::npos) << error(m);
  m = texturedPlane(textured, 10497);
  m.materials.textures_json = R"([{"extensions": {"KHR_texture_basisu": {"source": 0}}}])";
  EXPECT_NE(error(m).find("no PNG or JPEG source"), std::string::npos);
  m = texturedPlane(textured, 10497);
  m.mesh.UV.resize(0, 2);
  EXPECT_NE(error(m).find("no TEXCOORD_0"), std::string::npos);
  m = texturedPlane(textured, 12345);
  EXPECT_NE(error(m).find("wrap mode"), std::string::npos);
  m = texturedPlane({{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}, {"texCoord", "zero"}}}}}}, 10497);
  EXPECT_NE(error(m).find("texCoord is not an integer"), std::string::npos);
  m = texturedPlane({{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 4294967296ull}}}}}}, 10497);
  EXPECT_NE(error(m).find("no texture index"), std::string::npos) << error(m);
  m = texturedPlane({{"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 1, 1}}}}}, 10497);
  EXPECT_NE(error(m).find("baseColorFactor"), std::string::npos);
  // The decoded textures' budget: 16×8 = 128 pixels do not fit in 100.
  auto small = makeBaseColorValues(texturedPlane(textured, 10497), 100);
  EXPECT_EQ(small.status().code(), StatusCode::kResourceExhausted);
  EXPECT_TRUE(makeBaseColorValues(texturedPlane(textured, 10497), 128).isOk());
  // A material no primitive uses is not read: its broken texture does not matter.
  m = texturedPlane(textured, 10497);
  json both = json::array({textured, {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 7}}}}}}});
  m.materials.materials_json = both.dump();
  EXPECT_TRUE(makeBaseColorValues(m).isOk());
}

}  // namespace
}  // namespace sigparam
