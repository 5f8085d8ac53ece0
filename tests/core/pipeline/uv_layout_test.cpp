// BakeOptions::uv: keep bakes onto the target's TEXCOORD_0 unchanged, repack keeps every island's
// shape (a similarity: one scale, a rotation by a multiple of 90°, a translation) and packs the
// islands again by their signal error; stacked islands share texels and get one least-squares
// value; what cannot be kept is refused with a message that says why.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <complex>
#include <map>
#include <string>
#include <vector>

#include "pipeline_inputs.h"
#include "sigparam/charts/chart.h"
#include "sigparam/mesh/gltf_io.h"
#include "sigparam/mesh/mesh_io.h"
#include "sigparam/pipeline/bake.h"

namespace sigparam {
namespace {

nlohmann::json reportOf(BakeOutputs const& out) { return nlohmann::json::parse(*out.find("report.json")); }

Mesh loaded(std::string const& glb) {
  Result<LoadedMesh> m = loadMeshBytes(glb, "result.glb");
  EXPECT_TRUE(m.isOk()) << m.status().toString();
  return m.isOk() ? m->mesh : Mesh{};
}

// mushroom-low with "authored" UVs: the geometric-stretch atlas sigparam makes at 256 (a layout that
// knows nothing of the signal, as an unwrapper's or an artist's), as result.glb.
BakeInputs authored(std::string const& model) {
  static std::map<std::string, std::string> cache;
  BakeInputs in = testing::bundledPair(model);
  if (!cache.count(model)) {
    BakeOptions o;
    o.metric = "stretch";
    o.size = 256;
    o.threads = 0;
    o.preview = false;
    Result<BakeOutputs> out = bake(in, o, {});
    EXPECT_TRUE(out.isOk()) << out.status().toString();
    cache[model] = out.isOk() ? *out->find("result.glb") : std::string();
  }
  in.mesh_bytes = cache[model];
  in.mesh_name = model + "-authored.glb";
  return in;
}

BakeOptions layout(std::string const& uv) {
  BakeOptions o;
  o.uv = uv;
  o.size = 256;
  o.bits = 16;
  o.threads = 0;
  o.preview = false;
  return o;
}

TEST(UvLayout, KeepBakesOntoTheTargetsUvsUnchanged) {
  BakeInputs in = authored("mushroom");
  {  // Its tangent frames made other than a recomputation would give: T and w negated (B unchanged).
    Mesh m = loaded(in.mesh_bytes);
    ASSERT_TRUE(m.hasAttribute("TANGENT"));
    m.attributes["TANGENT"] *= -1.0;
    Result<std::string> glb = writeGlb(m);
    ASSERT_TRUE(glb.isOk()) << glb.status().toString();
    in.mesh_bytes = *glb;
  }
  Result<BakeOutputs> out = bake(in, layout("keep"), {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  Mesh const before = loaded(in.mesh_bytes), after = loaded(*out->find("result.glb"));
  ASSERT_EQ(before.numFaces(), after.numFaces());
  double worst = 0;
  for (int f = 0; f < before.numFaces(); ++f)
    for (int k = 0; k < 3; ++k)
      worst = std::max(worst, (before.UV.row(before.F(f, k)) - after.UV.row(after.F(f, k))).cwiseAbs().maxCoeff());
  EXPECT_EQ(worst, 0.0) << "float UVs written back as they were read";
  // The target's own tangent frames (valid ones: it is a result itself) are kept, as the normal
  // maps made for it were made in them.
  ASSERT_TRUE(before.hasAttribute("TANGENT") && after.hasAttribute("TANGENT"));
  double frames = 0;
  for (int f = 0; f < before.numFaces(); ++f)
    for (int k = 0; k < 3; ++k)
      frames = std::max(frames, (before.attributes.at("TANGENT").row(before.F(f, k)) -
                                 after.attributes.at("TANGENT").row(after.F(f, k))).cwiseAbs().maxCoeff());
  EXPECT_LT(frames, 1e-6);  // the writer's float32 renormalization
  nlohmann::json const r = reportOf(*out);
  EXPECT_EQ(r["uv"], "keep");
  EXPECT_EQ(r["charts"].get<int>(), chartsFromUvIslands(before)->count);
  EXPECT_EQ(r["overlapping_texels"].get<int64_t>(), 0);
  EXPECT_GT(r["sae"]["measured"].get<double>(), 0);
}

// The scene of the glTF assets has a base-colour texture on its own TEXCOORD_0: a normal map baked
// onto those UVs (--uv keep) leaves it fitting, so result.glb carries it, its image as it was, beside
// the baked normalTexture.
TEST(UvLayout, KeepCarriesTheInputsTexturesTheBakeDoesNotReplace) {
  BakeInputs in;
  in.mesh_bytes = testing::readFile(std::string(SIGPARAM_GLTF_ASSETS_DIR) + "/scene.glb");
  in.mesh_name = "scene.glb";
  Result<BakeOutputs> out = bake(in, layout("keep"), {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  Result<LoadedMesh> input = loadGltf(in.mesh_bytes, "scene.glb", {.load_images = true});
  Result<LoadedMesh> result = loadGltf(*out->find("result.glb"), "result.glb", {.load_images = true});
  ASSERT_TRUE(input.isOk() && result.isOk());
  Result<std::vector<int>> color = slotImages(*result, GltfWriteOptions::Material::kBaseColor);
  Result<std::vector<int>> normal = slotImages(*result, GltfWriteOptions::Material::kNormal);
  ASSERT_TRUE(color.isOk() && normal.isOk());
  for (size_t p = 0; p < color->size(); ++p) {
    ASSERT_GE((*color)[p], 0) << p;
    EXPECT_EQ(result->images[size_t((*color)[p])].bytes, input->images[0].bytes);
    EXPECT_EQ(result->images[size_t((*normal)[p])].bytes, *out->find("texture.png"));
  }
  nlohmann::json const r = reportOf(*out);
  for (nlohmann::json const& w : r["warnings"])
    EXPECT_EQ(w.get<std::string>().find("baseColorTexture"), std::string::npos) << w;
}

// An image the bake cannot read (an external URI in bytes without their folder, as a server gets
// them) does not stop a --uv keep bake: it bakes, and says that result.glb does not carry it.
TEST(UvLayout, KeepBakesWhenTheInputsImagesCannotBeRead) {
  nlohmann::json doc =
      nlohmann::json::parse(testing::readFile(std::string(SIGPARAM_GLTF_ASSETS_DIR) + "/scene-embedded.gltf"));
  doc["images"][0] = {{"uri", "elsewhere.png"}};
  BakeInputs in;
  in.mesh_bytes = doc.dump();
  in.mesh_name = "scene.gltf";
  Result<BakeOutputs> out = bake(in, layout("keep"), {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  bool said = false;
  nlohmann::json const r = reportOf(*out);
  for (nlohmann::json const& w : r["warnings"])
    said |= w.get<std::string>().find("does not carry its textures") != std::string::npos;
  EXPECT_TRUE(said) << r["warnings"].dump();
}

// The glTF assets (tests/assets) carry a planar projection as TEXCOORD_0: one island folds onto
// itself (front and back), so keep reports shared texels and mirrored faces instead of refusing;
// the quantized form (gltfpack's 12-bit integer UVs with their dequantization in
// KHR_texture_transform) keeps the same UVs, up to its quantization, once the transform is applied.
TEST(UvLayout, KeepTakesQuantizedUvsAfterTheirTextureTransform) {
  auto assetBake = [](std::string const& file) {
    BakeInputs in;
    in.mesh_bytes = testing::readFile(std::string(SIGPARAM_GLTF_ASSETS_DIR) + "/" + file);
    in.mesh_name = file;
    in.mesh_dir = SIGPARAM_GLTF_ASSETS_DIR;
    BakeOptions o = layout("keep");
    o.size = 128;
    return bake(in, o, {});
  };
  Result<BakeOutputs> plain = assetBake("scene.gltf"), quantized = assetBake("scene-quantized.glb");
  ASSERT_TRUE(plain.isOk()) << plain.status().toString();
  ASSERT_TRUE(quantized.isOk()) << quantized.status().toString();
  nlohmann::json const r = reportOf(*plain);
  EXPECT_GT(r["overlapping_texels"].get<int64_t>(), 0);
  EXPECT_GT(r["flipped_triangles"].get<int64_t>(), 0);
  Mesh const a = loaded(*plain->find("result.glb")), b = loaded(*quantized->find("result.glb"));
  ASSERT_EQ(a.numFaces(), b.numFaces());
  // The forms may order faces differently: each face of a against b's face of the nearest centroid,
  // corner by nearest corner (positions are quantized too).
  auto centroid = [](Mesh const& m, int f) -> Eigen::Vector3d {
    return (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))).transpose() / 3;
  };
  double worst = 0;
  for (int f = 0; f < a.numFaces(); ++f) {
    int g = 0;
    for (int h = 1; h < b.numFaces(); ++h)
      if ((centroid(b, h) - centroid(a, f)).squaredNorm() < (centroid(b, g) - centroid(a, f)).squaredNorm()) g = h;
    for (int k = 0; k < 3; ++k) {
      int best = 0;
      for (int l = 1; l < 3; ++l)
        if ((b.V.row(b.F(g, l)) - a.V.row(a.F(f, k))).squaredNorm() < (b.V.row(b.F(g, best)) - a.V.row(a.F(f, k))).squaredNorm())
          best = l;
      worst = std::max(worst, (a.UV.row(a.F(f, k)) - b.UV.row(b.F(g, best))).cwiseAbs().maxCoeff());
    }
  }
  // gltfpack's 12-bit texcoords over the assets' [0.05, 0.95]: half a step
  EXPECT_LT(worst, 0.5 * 0.9 / 4095 + 1e-6) << "within the UVs' quantization";
}

// Per island of `before` (TEXCOORD_0 islands), `after`'s UVs are before's scaled by one factor,
// rotated by a multiple of 90° (orientation kept) and moved; returns the largest relative misfit.
double worstSimilarityMisfit(Mesh const& before, Mesh const& after, int* islands) {
  ChartSet const set = *chartsFromUvIslands(before);
  *islands = set.count;
  std::vector<std::vector<int>> const lists = chartFaceLists(set);
  double worst = 0;
  for (std::vector<int> const& faces : lists) {
    // The map of the island's first face's corners fixes scale, rotation and offset.
    auto uvIn = [&](int f, int k) -> Eigen::Vector2d { return before.UV.row(before.F(f, k)).transpose(); };
    auto uvOut = [&](int f, int k) -> Eigen::Vector2d { return after.UV.row(after.F(f, k)).transpose(); };
    int const f0 = faces.front();
    Eigen::Vector2d const a = uvIn(f0, 1) - uvIn(f0, 0), b = uvOut(f0, 1) - uvOut(f0, 0);
    // b = s·R·a with R a rotation: the complex quotient b / a.
    std::complex<double> const q = std::complex<double>(b.x(), b.y()) / std::complex<double>(a.x(), a.y());
    double const s = std::abs(q);
    double const quarter = std::arg(q) / (M_PI / 2);
    worst = std::max(worst, std::abs(quarter - std::round(quarter)));
    double extent = 0;
    for (int f : faces)
      for (int k = 0; k < 3; ++k) extent = std::max(extent, (uvOut(f, k) - uvOut(f0, 0)).norm());
    for (int f : faces) {
      for (int k = 0; k < 3; ++k) {
        std::complex<double> const din(uvIn(f, k).x() - uvIn(f0, 0).x(), uvIn(f, k).y() - uvIn(f0, 0).y());
        std::complex<double> const predicted = q * din;
        Eigen::Vector2d const dout = uvOut(f, k) - uvOut(f0, 0);
        double const miss = std::abs(predicted - std::complex<double>(dout.x(), dout.y()));
        // float UVs: a few ulps of the island's extent, plus the scale's float error
        worst = std::max(worst, miss / std::max(extent, 1e-3 * s));
      }
    }
  }
  return worst;
}

TEST(UvLayout, RepackKeepsEveryIslandsShapeAndLowersTheErrorOfKeep) {
  BakeInputs in = authored("mushroom");
  BakeOptions ko = layout("keep"), ro = layout("repack");
  ko.texels = ro.texels = "lsq";  // the same texels: the layouts differ, nothing else
  Result<BakeOutputs> keep = bake(in, ko, {});
  Result<BakeOutputs> repack = bake(in, ro, {});
  ASSERT_TRUE(keep.isOk()) << keep.status().toString();
  ASSERT_TRUE(repack.isOk()) << repack.status().toString();
  int islands = 0;
  double const misfit = worstSimilarityMisfit(loaded(in.mesh_bytes), loaded(*repack->find("result.glb")), &islands);
  EXPECT_LT(misfit, 1e-4) << "each island a similarity of its input";
  nlohmann::json const rk = reportOf(*keep), rr = reportOf(*repack);
  EXPECT_EQ(rr["uv"], "repack");
  EXPECT_EQ(rr["charts"].get<int>(), islands);
  EXPECT_EQ(rr["overlapping_texels"].get<int64_t>(), 0);
  EXPECT_EQ(rr["flipped_triangles"].get<int64_t>(), 0);
  double const k = rk["sae"]["measured"].get<double>(), r = rr["sae"]["measured"].get<double>();
  std::printf("mushroom 256, authored = stretch atlas: SAE keep %.6f, repack %.6f (%d islands)\n", k, r, islands);
  EXPECT_LT(r, k) << "texels where the signal needs them";
}

TEST(UvLayout, RepackDoesNotDependOnTheThreads) {
  BakeInputs in = authored("mushroom");
  BakeOptions o = layout("repack");
  o.threads = 1;
  Result<BakeOutputs> one = bake(in, o, {});
  o.threads = 2;
  Result<BakeOutputs> two = bake(in, o, {});
  ASSERT_TRUE(one.isOk() && two.isOk());
  EXPECT_EQ(*one->find("result.glb"), *two->find("result.glb"));
}

// Two unit squares in different places with the same UVs (stacked islands), carrying the attribute
// _S = 0.8x on one and 0.8x + 0.2 on the other (within [0, 1], the attribute's stored range). One
// texture cannot hold both: the least-squares texels hold their mean, so the error is exactly 0.1
// everywhere; a point sample takes one square's value (the other then misses by 0.2: RMS 0.2/√2).
std::string stackedSquares(double u_shift = 0) {
  Mesh m;
  m.V.resize(8, 3);
  m.UV.resize(8, 2);
  Eigen::MatrixXd s(8, 1);
  for (int square = 0; square < 2; ++square) {
    for (int c = 0; c < 4; ++c) {
      int const v = 4 * square + c;
      double const x = c == 1 || c == 2 ? 1 : 0, y = c >= 2 ? 1 : 0;
      m.V.row(v) << x, y, 3.0 * square;
      m.UV.row(v) << 0.1 + 0.8 * x + u_shift, 0.1 + 0.8 * y;
      s(v, 0) = 0.8 * x + 0.2 * square;
    }
  }
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7;
  m.attributes["_S"] = s;
  Result<std::string> glb = writeGlb(m);
  EXPECT_TRUE(glb.isOk()) << glb.status().toString();
  return glb.isOk() ? *glb : std::string();
}

BakeInputs ownAttribute(std::string glb) {
  BakeInputs in;
  in.mesh_bytes = std::move(glb);
  in.mesh_name = "stacked.glb";
  return in;
}

TEST(UvLayout, StackedIslandsShareTexelsAndGetTheirLeastSquaresValue) {
  BakeOptions o = layout("keep");
  o.signal_kind = "attribute:_S";
  o.size = 64;
  Result<BakeOutputs> lsq = bake(ownAttribute(stackedSquares()), o, {});
  ASSERT_TRUE(lsq.isOk()) << lsq.status().toString();
  nlohmann::json const r = reportOf(*lsq);
  EXPECT_GT(r["overlapping_texels"].get<int64_t>(), 40 * 40) << "the squares' texels, counted once";
  bool warned = false;
  for (auto const& w : r["warnings"]) warned |= w.get<std::string>().find("least-squares value") != std::string::npos;
  EXPECT_TRUE(warned) << r["warnings"].dump();
  EXPECT_NEAR(r["sae"]["measured"].get<double>(), 0.1, 1e-4) << "the mean of 0 and 0.2 off";

  o.texels = "point";
  Result<BakeOutputs> point = bake(ownAttribute(stackedSquares()), o, {});
  ASSERT_TRUE(point.isOk()) << point.status().toString();
  EXPECT_GT(reportOf(*point)["sae"]["measured"].get<double>(), 0.12) << "one square's value: 0.2 off on the other";
}

TEST(UvLayout, WhatCannotBeKeptIsRefusedWithTheReason) {
  BakeOptions o = layout("keep");
  o.signal_kind = "attribute:_S";
  Result<BakeOutputs> outside = bake(ownAttribute(stackedSquares(0.5)), o, {});
  EXPECT_EQ(outside.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(outside.status().message().find("outside [0, 1]"), std::string::npos) << outside.status().toString();
  // Repacking lays the same islands out again inside the texture.
  o.uv = "repack";
  Result<BakeOutputs> repacked = bake(ownAttribute(stackedSquares(0.5)), o, {});
  EXPECT_TRUE(repacked.isOk()) << repacked.status().toString();

  // bundled mushroom-low has no TEXCOORD_0
  for (std::string const uv : {"keep", "repack"}) {
    Result<BakeOutputs> none = bake(testing::bundledPair("mushroom"), layout(uv), {});
    EXPECT_EQ(none.status().code(), StatusCode::kInvalidArgument) << uv;
    EXPECT_NE(none.status().message().find("TEXCOORD_0"), std::string::npos) << none.status().toString();
  }
  BakeOptions bad = layout("keep");
  bad.charts = "components";
  EXPECT_NE(validateBakeOptions(bad).message().find("options.charts"), std::string::npos);
  bad = layout("repack");
  bad.tune_stretch_fraction = true;
  EXPECT_NE(validateBakeOptions(bad).message().find("tune_stretch_fraction"), std::string::npos);
  bad = layout("rebuild");
  EXPECT_NE(validateBakeOptions(bad).message().find("options.uv"), std::string::npos);
}

}  // namespace
}  // namespace sigparam
