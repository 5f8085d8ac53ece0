// BakeOptions::maps: several maps in one atlas. The atlas serves the weighted sum of the maps'
// tensors (each map weighted by the mean energy over its own), every map gets its own texture and
// material slot, and is measured on its own; what cannot be combined is refused. And
// BakeOptions::supersample, automatic for textured sources such as this one.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <string>

#include "pipeline_inputs.h"
#include "sigparam/pipeline/bake.h"

namespace sigparam {
namespace {

using nlohmann::json;
using testing::glbJson;
using testing::glbImageBytes;

// mushroom-low with mushroom-high-textured.glb (tests/assets: the high mesh with a procedural
// baseColorTexture on planar UVs) as the source of both maps.
BakeInputs texturedMushroom() {
  BakeInputs in = testing::bundledPair("mushroom");
  in.signal_bytes = testing::readFile(std::string(SIGPARAM_GLTF_ASSETS_DIR) + "/mushroom-high-textured.glb");
  in.signal_name = "mushroom-high-textured.glb";
  return in;
}

BakeOptions options(std::string const& maps) {
  BakeOptions o;
  o.maps = maps;
  o.size = 256;
  o.threads = 0;
  o.preview = false;
  return o;
}


double measured(BakeOutputs const& out) {
  return json::parse(*out.find("report.json"))["sae"]["measured"].get<double>();
}

TEST(Maps, EveryMapHasItsTextureSlotAndMeasurement) {
  Result<BakeOutputs> out = bake(texturedMushroom(), options("normal, basecolor"), {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  ASSERT_NE(out->find("texture-normal.png"), nullptr);
  ASSERT_NE(out->find("texture-basecolor.png"), nullptr);
  EXPECT_EQ(out->find("texture.png"), nullptr);
  std::string const& glb = *out->find("result.glb");
  json const doc = glbJson(glb);
  json const& material = doc["materials"][0];
  int const normal = material["normalTexture"]["index"], color = material["pbrMetallicRoughness"]["baseColorTexture"]["index"];
  EXPECT_NE(normal, color);
  EXPECT_EQ(glbImageBytes(glb, doc, doc["textures"][normal]["source"]), *out->find("texture-normal.png"));
  EXPECT_EQ(glbImageBytes(glb, doc, doc["textures"][color]["source"]), *out->find("texture-basecolor.png"));
  json const& extras = doc["asset"]["extras"];
  ASSERT_EQ(extras["maps"].size(), 2u);
  EXPECT_EQ(extras["signal"], extras["maps"][0]);
  EXPECT_EQ(extras["maps"][1]["kind"], "basecolor");
  EXPECT_EQ(extras["maps"][1]["transfer"], "srgb");
  EXPECT_EQ(extras["maps"][1]["texture"], "texture-basecolor.png");
  EXPECT_EQ(extras["maps"][1]["image"], doc["textures"][color]["source"]);

  json const r = json::parse(*out->find("report.json"));
  ASSERT_EQ(r["maps"].size(), 2u);
  // Each map weighted so that weight × energy is the maps' mean energy.
  double const e0 = r["maps"][0]["energy"], e1 = r["maps"][1]["energy"];
  EXPECT_GT(e0, 0);
  EXPECT_GT(e1, 0);
  EXPECT_NEAR(r["maps"][0]["weight"].get<double>() * e0, (e0 + e1) / 2, 1e-9 * (e0 + e1));
  EXPECT_NEAR(r["maps"][1]["weight"].get<double>() * e1, (e0 + e1) / 2, 1e-9 * (e0 + e1));
  EXPECT_EQ(r["maps"][0]["slot"], "normal");
  EXPECT_EQ(r["maps"][1]["slot"], "base-color");
  EXPECT_EQ(r["sae"]["measured"], r["maps"][0]["sae"]["measured"]);
  EXPECT_GT(r["maps"][1]["sae"]["measured"].get<double>(), 0);
}

// One atlas for both maps against the alternatives at the same size: each map in an atlas of its
// own (two UV sets), and the base colour in the normal map's atlas (one UV set, made for one map).
TEST(Maps, TheSharedAtlasServesBothMaps) {
  BakeInputs const in = texturedMushroom();
  Result<BakeOutputs> shared = bake(in, options("normal,basecolor"), {});
  BakeOptions o = options("");
  Result<BakeOutputs> normal = bake(in, o, {});
  o.signal_kind = "basecolor";
  Result<BakeOutputs> color = bake(in, o, {});
  ASSERT_TRUE(shared.isOk() && normal.isOk() && color.isOk());
  BakeInputs in_normal_atlas = in;
  in_normal_atlas.mesh_bytes = *normal->find("result.glb");
  in_normal_atlas.mesh_name = "normal-atlas.glb";
  o.uv = "keep";
  o.texels = "point";
  Result<BakeOutputs> color_in_normal_atlas = bake(in_normal_atlas, o, {});
  ASSERT_TRUE(color_in_normal_atlas.isOk()) << color_in_normal_atlas.status().toString();
  json const r = json::parse(*shared->find("report.json"));
  double const shared_normal = r["maps"][0]["sae"]["measured"], shared_color = r["maps"][1]["sae"]["measured"];
  std::printf("mushroom 256: normal shared %.5f own %.5f; basecolor shared %.5f own %.5f in the normal atlas %.5f\n",
              shared_normal, measured(*normal), shared_color, measured(*color), measured(*color_in_normal_atlas));
  EXPECT_LT(shared_normal, 1.1 * measured(*normal));
  EXPECT_LT(shared_color, 1.1 * measured(*color));
  EXPECT_LT(shared_color, 0.8 * measured(*color_in_normal_atlas));
}

TEST(Maps, DoNotDependOnTheThreads) {
  BakeOptions o = options("basecolor,normal");
  o.threads = 1;
  Result<BakeOutputs> one = bake(texturedMushroom(), o, {});
  o.threads = 2;
  Result<BakeOutputs> two = bake(texturedMushroom(), o, {});
  ASSERT_TRUE(one.isOk() && two.isOk());
  EXPECT_EQ(*one->find("result.glb"), *two->find("result.glb"));
  EXPECT_EQ(*one->find("texture-basecolor.png"), *two->find("texture-basecolor.png"));
}

// The textured source's 512² texture against the atlas's texels: at 64² point texels get the 4 × 4
// box filter (and a lower SAE than point samples), at 512² none (it would blur what the texels can
// hold). Least-squares texels get it at 256² too, as points_per_texel; at that size their
// quadrature already has 16 points per texel (LsqTexelOptions), so it changes only the point
// samples the solve starts from, and the solution stays within the solver's tolerance.
TEST(Supersample, AutomaticWhereTheSourceTextureIsFiner) {
  auto run = [](int size, std::string const& texels, int supersample) {
    BakeOptions o = options("");
    o.signal_kind = "basecolor";
    o.size = size;
    o.texels = texels;
    o.supersample = supersample;
    Result<BakeOutputs> out = bake(texturedMushroom(), o, {});
    EXPECT_TRUE(out.isOk()) << out.status().toString();
    return out.isOk() ? json::parse(*out->find("report.json")) : json();
  };
  json const small = run(64, "point", 0), plain = run(64, "point", 1);
  EXPECT_EQ(small["supersample"], 4);
  EXPECT_EQ(plain["supersample"], 1);
  // 0.1648 against 0.1763 (−6.5 %; −16 % with footprint gutters, which gave the atlas fewer texels)
  EXPECT_LT(small["sae"]["measured"].get<double>(), 0.95 * plain["sae"]["measured"].get<double>());
  EXPECT_EQ(run(512, "point", 0)["supersample"], 1);
  json const lsq = run(256, "lsq", 0);
  EXPECT_GE(lsq["supersample"].get<int>(), 3);
  double const with = lsq["sae"]["measured"].get<double>(), without = run(256, "lsq", 1)["sae"]["measured"].get<double>();
  std::printf("textured mushroom 256, least-squares texels: SAE %.9g with the automatic supersample, %.9g without\n",
              with, without);
  EXPECT_NEAR(with, without, 0.002 * without);
  // A vertex-attribute signal has no texels to be finer than.
  BakeOptions o = options("");
  o.size = 64;
  Result<BakeOutputs> normals = bake(testing::bundledPair("mushroom"), o, {});
  ASSERT_TRUE(normals.isOk());
  EXPECT_EQ(json::parse(*normals->find("report.json"))["supersample"], 1);
  o.supersample = 5;
  EXPECT_NE(validateBakeOptions(o).message().find("options.supersample"), std::string::npos);
}

TEST(Maps, WhatCannotBeCombinedIsRefused) {
  auto refused = [](BakeOptions const& o, std::string const& what) {
    Status const s = validateBakeOptions(o);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << o.maps;
    EXPECT_NE(s.message().find(what), std::string::npos) << s.message();
  };
  refused(options("normal"), "at least two");
  refused(options("normal,normal"), "listed twice");
  refused(options("color,basecolor"), "same material slot");
  refused(options("normal,shininess"), "'shininess'");
  BakeOptions o = options("normal,basecolor");
  o.target_sae = 0.01;
  o.size = 0;
  refused(o, "options.target_sae");
  o = options("normal,basecolor");
  o.material_slot = "emissive";
  refused(o, "options.material_slot");
  o = options("normal,basecolor");
  o.signal_kind = "color";
  refused(o, "give one or the other");
  o = options("normal,basecolor");
  o.tune_stretch_fraction = true;
  refused(o, "tune_stretch_fraction");
  // Two maps of which one has no slot (an attribute) are fine.
  EXPECT_TRUE(validateBakeOptions(options("normal,attribute:_AO")).isOk());
}

}  // namespace
}  // namespace sigparam
