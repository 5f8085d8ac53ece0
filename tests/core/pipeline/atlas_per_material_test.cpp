// BakeOptions::atlas_per "material": the faces of each material get an atlas and a texture per map
// of their own, each output material's slots name its own textures, the whole result is measured
// with every atlas at once, and what cannot be told apart by material is refused.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <iterator>
#include <set>
#include <vector>
#include <string>

#include "pipeline_inputs.h"
#include "sigparam/eval/atlas_check.h"
#include "sigparam/image/png_io.h"
#include "sigparam/mesh/gltf_io.h"
#include "sigparam/pipeline/bake.h"
#include "sigparam/pipeline/memory_estimate.h"

namespace sigparam {
namespace {

using nlohmann::json;
using testing::glbJson;
using testing::glbImageBytes;

// tests/assets scene.glb: mesh "Mushroom" (material 0 "Cap", 934 faces) instanced twice and mesh
// "Nefertiti" (material 1 "Stone", 562 faces) once; the signal is its own NORMAL.
BakeInputs scene(std::string const& file = "scene.glb") {
  BakeInputs in;
  in.mesh_bytes = testing::readFile(std::string(SIGPARAM_GLTF_ASSETS_DIR) + "/" + file);
  in.mesh_name = file;
  return in;
}

BakeOptions perMaterial() {
  BakeOptions o;
  o.atlas_per = "material";
  o.size = 128;
  o.bits = 16;
  o.threads = 0;
  o.preview = false;
  return o;
}


// --chart-count budget weighs each material's atlas on its own: every atlas of report.json lists its
// tries (its default segmentation's first, one chosen, the one baked), and the top level has none.
TEST(AtlasPerMaterial, EachAtlasWeighsItsOwnChartBudget) {
  BakeOptions o = perMaterial();
  o.size = 64;
  o.chart_count = "budget";
  Result<BakeOutputs> out = bake(scene(), o, {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  json const r = json::parse(*out->find("report.json"));
  EXPECT_FALSE(r.contains("chart_budget"));
  ASSERT_EQ(r["atlases"].size(), 2u);
  int charts = 0;
  for (json const& a : r["atlases"]) {
    ASSERT_TRUE(a.contains("chart_budget")) << a.dump();
    json const& tries = a["chart_budget"];
    EXPECT_EQ(tries[0]["max_charts"].get<int>(), 64);
    int chosen = 0;
    for (json const& t : tries) {
      if (!t["chosen"].get<bool>()) continue;
      ++chosen;
      EXPECT_EQ(t["charts"].get<int>(), a["charts"].get<int>()) << tries.dump();
    }
    EXPECT_EQ(chosen, 1) << tries.dump();
    charts += a["charts"].get<int>();
  }
  EXPECT_EQ(r["charts"].get<int>(), charts);
  // The top-level prediction's terms are the atlases' sums.
  for (std::string const term : {"area", "kink", "border", "quantization"}) {
    double sum = 0;
    for (json const& a : r["atlases"]) sum += a["sae"]["terms"][term].get<double>();
    EXPECT_NEAR(r["sae"]["terms"][term].get<double>(), sum, 1e-12 * sum) << term;
  }
}

TEST(AtlasPerMaterial, EachMaterialHasItsAtlasTextureAndMeasurement) {
  Result<BakeOutputs> out = bake(scene(), perMaterial(), {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  EXPECT_EQ(out->find("texture.png"), nullptr);
  ASSERT_NE(out->find("texture-material0.png"), nullptr);
  ASSERT_NE(out->find("texture-material1.png"), nullptr);
  std::string const& glb = *out->find("result.glb");
  json const doc = glbJson(glb);
  ASSERT_EQ(doc["materials"].size(), 2u);
  // Each material keeps its name and its normalTexture is its own atlas's texture.
  std::map<std::string, std::string> texture_of = {{"Cap", "texture-material0.png"}, {"Stone", "texture-material1.png"}};
  for (json const& m : doc["materials"]) {
    std::string const name = m["name"];
    int const t = m["normalTexture"]["index"];
    EXPECT_EQ(glbImageBytes(glb, doc, doc["textures"][t]["source"]), *out->find(texture_of.at(name))) << name;
  }
  json const& signal = doc["asset"]["extras"]["signal"];
  EXPECT_EQ(signal["atlas_per"], "material");
  EXPECT_EQ(signal["slot"], "normal");
  EXPECT_FALSE(signal.contains("texture"));
  EXPECT_FALSE(signal.contains("image"));

  json const r = json::parse(*out->find("report.json"));
  EXPECT_EQ(r["atlas_per"], "material");
  ASSERT_EQ(r["atlases"].size(), 2u);
  EXPECT_EQ(r["atlases"][0]["material"], 0);
  EXPECT_EQ(r["atlases"][1]["material"], 1);
  EXPECT_EQ(r["atlases"][0]["faces"], 2 * 934);
  EXPECT_EQ(r["atlases"][1]["faces"], 562);
  EXPECT_EQ(r["faces"], 2 * 934 + 562);
  EXPECT_EQ(r["charts"].get<int>(), r["atlases"][0]["charts"].get<int>() + r["atlases"][1]["charts"].get<int>());
  EXPECT_EQ(r["flipped_triangles"], 0);
  EXPECT_EQ(r["overlapping_texels"], 0);
  // The whole result's SAE (one stream of points over both atlases) is, up to the Monte-Carlo
  // error of 200,000 points, the area-weighted RMS of the atlases' own measurements.
  Result<LoadedMesh> result = loadGltf(glb, "result.glb");
  ASSERT_TRUE(result.isOk()) << result.status().toString();
  double area[2] = {0, 0};
  Mesh const& m = result->mesh;
  for (int f = 0; f < m.numFaces(); ++f) {
    int const material = result->primitives[size_t(m.face_primitive[size_t(f)])].material;
    std::string const name = doc["materials"][material]["name"];
    area[name == "Cap" ? 0 : 1] += faceArea(m, f);
  }
  double const a0 = r["atlases"][0]["sae"]["measured"], a1 = r["atlases"][1]["sae"]["measured"];
  double const combined = std::sqrt((area[0] * a0 * a0 + area[1] * a1 * a1) / (area[0] + area[1]));
  EXPECT_NEAR(r["sae"]["measured"].get<double>(), combined, 0.03 * combined);
  // Each atlas is a valid atlas of its own texture; together they overlap (both fill [0, 1]²).
  for (int material = 0; material < 2; ++material) {
    std::vector<int> faces;
    for (int f = 0; f < m.numFaces(); ++f)
      if (result->primitives[size_t(m.face_primitive[size_t(f)])].material == material) faces.push_back(f);
    AtlasCheck const c = checkAtlas(subMesh(m, faces), 128, 128);
    EXPECT_TRUE(c.valid()) << material << ": " << c.flipped_triangles << " flipped, " << c.overlapping_texels
                           << " overlapping";
  }
  EXPECT_GT(checkAtlas(m, 128, 128).overlapping_texels, 0);
}

// Each material gets a whole texture of its own: at the same size per texture, the per-material
// atlases hold the signal with less error than one atlas for the whole scene. The signal is the
// scene's base-colour texture (a gradient with a checker); its own normals are interpolated linearly
// over each face, which 16-bit texels hold to their quantization at either layout.
TEST(AtlasPerMaterial, LowersTheErrorOfOneSceneAtlasAtTheSameSize) {
  BakeOptions o = perMaterial();
  o.signal_kind = "basecolor";
  Result<BakeOutputs> own = bake(scene(), o, {});
  o.atlas_per = "scene";
  Result<BakeOutputs> shared = bake(scene(), o, {});
  ASSERT_TRUE(own.isOk() && shared.isOk());
  double const e_own = json::parse(*own->find("report.json"))["sae"]["measured"];
  double const e_shared = json::parse(*shared->find("report.json"))["sae"]["measured"];
  std::printf("scene base colour 128, 16-bit: per material %.6f, one atlas %.6f\n", e_own, e_shared);
  EXPECT_LT(e_own, 0.9 * e_shared);
}

TEST(AtlasPerMaterial, DoesNotDependOnTheThreads) {
  BakeOptions o = perMaterial();
  o.threads = 1;
  Result<BakeOutputs> one = bake(scene(), o, {});
  o.threads = 2;
  Result<BakeOutputs> two = bake(scene(), o, {});
  ASSERT_TRUE(one.isOk() && two.isOk());
  EXPECT_EQ(*one->find("result.glb"), *two->find("result.glb"));
  EXPECT_EQ(*one->find("texture-material1.png"), *two->find("texture-material1.png"));
}

// Several maps (the normal and the scene's own base-colour texture): one texture per map and per
// material, each material holding its own pair; each atlas reports its maps.
TEST(AtlasPerMaterial, SeveralMapsGetATexturePerMapAndMaterial) {
  BakeOptions o = perMaterial();
  o.maps = "normal,basecolor";
  o.external_textures = true;
  Result<BakeOutputs> out = bake(scene(), o, {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  for (char const* name : {"texture-normal-material0.png", "texture-basecolor-material0.png",
                           "texture-normal-material1.png", "texture-basecolor-material1.png"})
    EXPECT_NE(out->find(name), nullptr) << name;
  json const doc = glbJson(*out->find("result.glb"));
  std::set<std::string> uris;
  for (json const& m : doc["materials"]) {
    std::string const suffix = m["name"] == "Cap" ? "material0.png" : "material1.png";
    std::string const normal = doc["images"][doc["textures"][m["normalTexture"]["index"].get<int>()]["source"].get<int>()]["uri"];
    std::string const color =
        doc["images"][doc["textures"][m["pbrMetallicRoughness"]["baseColorTexture"]["index"].get<int>()]["source"].get<int>()]["uri"];
    EXPECT_EQ(normal, "texture-normal-" + suffix);
    EXPECT_EQ(color, "texture-basecolor-" + suffix);
    uris.insert(normal);
    uris.insert(color);
  }
  EXPECT_EQ(uris.size(), 4u);
  json const r = json::parse(*out->find("report.json"));
  ASSERT_EQ(r["maps"].size(), 2u);
  ASSERT_EQ(r["atlases"].size(), 2u);
  for (json const& a : r["atlases"]) {
    ASSERT_EQ(a["maps"].size(), 2u);
    EXPECT_EQ(a["textures"].size(), 2u);
    EXPECT_GT(a["maps"][1]["sae"]["measured"].get<double>(), 0);
  }
  EXPECT_GT(r["maps"][1]["sae"]["measured"].get<double>(), 0);
}

// --uv keep: each material's own layout in its own texture; the scene's UVs are kept as they are.
TEST(AtlasPerMaterial, KeepsEachMaterialsOwnUvsInItsOwnTexture) {
  BakeOptions o = perMaterial();
  o.uv = "keep";
  Result<BakeOutputs> out = bake(scene(), o, {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  Result<LoadedMesh> in = loadGltf(scene().mesh_bytes, "scene.glb");
  Result<LoadedMesh> result = loadGltf(*out->find("result.glb"), "result.glb");
  ASSERT_TRUE(in.isOk() && result.isOk());
  ASSERT_EQ(in->mesh.numFaces(), result->mesh.numFaces());
  double worst = 0;
  for (int f = 0; f < in->mesh.numFaces(); ++f)
    for (int k = 0; k < 3; ++k)
      worst = std::max(worst, (in->mesh.UV.row(in->mesh.F(f, k)) - result->mesh.UV.row(result->mesh.F(f, k))).norm());
  EXPECT_EQ(worst, 0);
  EXPECT_NE(out->find("texture-material0.png"), nullptr);
  EXPECT_NE(out->find("texture-material1.png"), nullptr);
}

// The overall fraction never decreases across the atlases, the second atlas starts where the first
// left off (not at the end), and a cancel during the second atlas ends the bake.
TEST(AtlasPerMaterial, ProgressRunsThroughEveryAtlasAndACancelStopsIt) {
  std::vector<Progress> events;
  Result<BakeOutputs> out = bake(scene(), perMaterial(), [&](Progress const& p) {
    events.push_back(p);
    return true;
  });
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  double last = 0, at_second = -1;
  for (Progress const& p : events) {
    EXPECT_GE(p.overall, last) << p.stage << " " << p.message;
    last = p.overall;
    if (at_second < 0 && p.message.rfind("material 1", 0) == 0) at_second = p.overall;
  }
  EXPECT_EQ(last, 1.0);
  EXPECT_GT(at_second, 0.1);
  EXPECT_LT(at_second, 0.9);
  bool second = false;
  Result<BakeOutputs> stopped = bake(scene(), perMaterial(), [&](Progress const& p) {
    second |= p.message.rfind("material 1", 0) == 0;
    return !(second && p.stage == "param");
  });
  ASSERT_FALSE(stopped.isOk());
  EXPECT_EQ(stopped.status().code(), StatusCode::kCancelled);
}

// --target-sae and --tune-stretch-fraction work per atlas: each searches its own size and tunes its
// own λ, and report.json says so per atlas.
TEST(AtlasPerMaterial, EachAtlasSearchesItsOwnSizeAndTunesItsOwnStretchFraction) {
  BakeOptions o = perMaterial();
  o.size = 0;
  o.target_sae = 1e-4;
  o.max_size = 256;
  Result<BakeOutputs> sized = bake(scene(), o, {});
  ASSERT_TRUE(sized.isOk()) << sized.status().toString();
  json const r = json::parse(*sized->find("report.json"));
  ASSERT_EQ(r["atlases"].size(), 2u);
  size_t tries = 0;
  for (json const& a : r["atlases"]) {
    ASSERT_TRUE(a["sae"].contains("baked_sizes")) << a.dump();
    EXPECT_EQ(a["sae"]["baked_sizes"].back(), a["size"][0]);
    tries += a["sae"]["baked_sizes"].size();
  }
  EXPECT_EQ(r["sae"]["baked_sizes"].size(), tries);
  o = perMaterial();
  o.size = 64;
  o.tune_stretch_fraction = true;
  Result<BakeOutputs> tuned = bake(scene(), o, {});
  ASSERT_TRUE(tuned.isOk()) << tuned.status().toString();
  json const t = json::parse(*tuned->find("report.json"));
  for (json const& a : t["atlases"]) {
    ASSERT_TRUE(a.contains("stretch_fraction_tuning")) << a.dump();
    EXPECT_EQ(a["stretch_fraction_tuning"]["tries"].size(), std::size(kTuneStretchFractions));
    EXPECT_GT(a["stretch_fraction"].get<double>(), 0);
  }
  EXPECT_EQ(t["stretch_fraction"], t["atlases"][0]["stretch_fraction"]);
}

// The memory limit counts every atlas's texture: a bake that fits as one scene atlas can be refused
// per material, before any heavy stage, naming the atlases.
TEST(AtlasPerMaterial, TheMemoryLimitCountsEveryAtlas) {
  BakeOptions o = perMaterial();
  o.size = 1024;
  int64_t const faces = 2 * 934 + 562;
  int64_t const one = estimateBakeBytes(faces, 0, 1024, false, false, 1, 1);
  int64_t const two = estimateBakeBytes(faces, 0, 1024, false, false, 1, 2);
  ASSERT_LT(one, two);
  o.max_memory_bytes = (one + two) / 2;
  Result<BakeOutputs> refused = bake(scene(), o, {});
  ASSERT_FALSE(refused.isOk());
  EXPECT_EQ(refused.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(refused.status().message().find("in each of 2 atlases"), std::string::npos) << refused.status().message();
  o.atlas_per = "scene";
  o.size = 128;  // the same limit admits the scene layout
  EXPECT_TRUE(bake(scene(), o, {}).isOk());
}

// A target of one material gets one atlas, with a note saying so.
TEST(AtlasPerMaterial, OneMaterialIsOneAtlasWithANote) {
  Result<BakeOutputs> out = bake(testing::bundledPair("mushroom"), perMaterial(), {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  EXPECT_NE(out->find("texture.png"), nullptr);
  json const r = json::parse(*out->find("report.json"));
  EXPECT_FALSE(r.contains("atlases"));
  bool noted = false;
  for (json const& w : r["warnings"]) noted |= w.get<std::string>().find("so it has one atlas") != std::string::npos;
  EXPECT_TRUE(noted) << r["warnings"].dump();
}

TEST(AtlasPerMaterial, WhatCannotBeToldApartByMaterialIsRefused) {
  BakeOptions o = perMaterial();
  o.normal_space = "object";  // an object-space normal map fills no slot
  Result<BakeOutputs> r = bake(scene(), o, {});
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("needs every map in a material slot"), std::string::npos) << r.status().message();
  o = perMaterial();
  o.atlas_per = "part";
  r = bake(scene(), o, {});
  ASSERT_FALSE(r.isOk());
  EXPECT_NE(r.status().message().find("options.atlas_per: 'part' is not scene or material"), std::string::npos)
      << r.status().message();
}

}  // namespace
}  // namespace sigparam
