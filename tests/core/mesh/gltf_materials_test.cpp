// The materials of a result (docs/FORMAT.md §7.1): keptMaterials keeps the input's properties
// without its textures; the writer fills the baked slot (GltfWriteOptions::Material) of each
// primitive's kept material.
#include <gtest/gtest.h>

#include "gltf_test_util.h"
#include "sigparam/mesh/gltf_io.h"

namespace sigparam {
namespace {

using testing::json;
using testing::splitGlb;
using M = GltfWriteOptions::Material;

json docOf(std::string const& glb) {
  json doc;
  std::string bin;
  splitGlb(glb, doc, bin);
  return doc;
}

Mesh triangleWithUv() {
  Mesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  m.UV.resize(3, 2);
  m.UV << 0, 0, 1, 0, 0, 1;
  return m;
}

// A triangle with UVs loaded as one primitive of input material 0, without a node hierarchy (the
// one-node form of writeGlbWithScene).
LoadedMesh oneMaterialTriangle() {
  LoadedMesh source;
  source.mesh = triangleWithUv();
  source.mesh.face_primitive = {0};
  GltfPrimitiveSource p;
  p.mesh = 0;
  p.primitive = 0;
  p.material = 0;
  source.primitives = {p};
  return source;
}

TEST(GltfMaterials, KeptMaterialsKeepEveryPropertyButTheTextures) {
  json const input = json::array(
      {{{"name", "Paint"},
        {"doubleSided", true},
        {"alphaMode", "MASK"},
        {"alphaCutoff", 0.3},
        {"emissiveFactor", {0.1, 0.2, 0.3}},
        {"extras", {{"id", 7}}},
        {"normalTexture", {{"index", 0}}},
        {"occlusionTexture", {{"index", 1}}},
        {"pbrMetallicRoughness",
         {{"baseColorFactor", {0.5, 0.5, 0.5, 1}}, {"baseColorTexture", {{"index", 0}}}, {"roughnessFactor", 0.4},
          {"metallicRoughnessTexture", {{"index", 2}}}}},
        {"extensions",
         {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}},
          {"KHR_materials_clearcoat", {{"clearcoatFactor", 1.0}, {"clearcoatTexture", {{"index", 3}}}}}}}},
       {{"name", "Plain"}, {"pbrMetallicRoughness", {{"metallicFactor", 0.0}}}},
       42});
  KeptMaterials const kept = keptMaterials(input.dump());
  ASSERT_EQ(kept.materials.size(), 3u);
  json const paint = json::parse(kept.materials[0]);
  json const want = {{"name", "Paint"},
                     {"doubleSided", true},
                     {"alphaMode", "MASK"},
                     {"alphaCutoff", 0.3},
                     {"emissiveFactor", {0.1, 0.2, 0.3}},
                     {"extras", {{"id", 7}}},
                     {"pbrMetallicRoughness", {{"baseColorFactor", {0.5, 0.5, 0.5, 1}}, {"roughnessFactor", 0.4}}},
                     {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}}};
  EXPECT_EQ(paint, want) << paint.dump();
  EXPECT_EQ(json::parse(kept.materials[1]), input[1]);
  EXPECT_EQ(json::parse(kept.materials[2]), json::object());
  ASSERT_EQ(kept.warnings.size(), 1u);
  for (char const* lost : {"'Paint'", "normalTexture", "occlusionTexture", "baseColorTexture",
                           "metallicRoughnessTexture", "KHR_materials_clearcoat"})
    EXPECT_NE(kept.warnings[0].find(lost), std::string::npos) << lost << ": " << kept.warnings[0];
  // The slot the bake fills is replaced, not lost: no word about it.
  KeptMaterials const normal_bake = keptMaterials(input.dump(), M::kNormal);
  EXPECT_EQ(json::parse(normal_bake.materials[0]), want);
  ASSERT_EQ(normal_bake.warnings.size(), 1u);
  EXPECT_EQ(normal_bake.warnings[0].find("normalTexture"), std::string::npos) << normal_bake.warnings[0];
  EXPECT_NE(normal_bake.warnings[0].find("baseColorTexture"), std::string::npos) << normal_bake.warnings[0];
  KeptMaterials const plain = keptMaterials(json::array({input[1]}).dump(), M::kBaseColor);
  EXPECT_TRUE(plain.warnings.empty());
  EXPECT_TRUE(keptMaterials("").materials.empty());
  EXPECT_TRUE(keptMaterials("not json").materials.empty());
}

TEST(GltfMaterials, MalformedPropertiesAreDroppedSoThatTheResultValidates) {
  json const input = json::array({{{"name", "Odd"},
                                   {"pbrMetallicRoughness", 5},
                                   {"alphaMode", 3},
                                   {"doubleSided", "x"},
                                   {"emissiveFactor", {2.0, 0.0, 0.0}},
                                   {"unknownKey", 1},
                                   {"extensions", {{"KHR_x", 4}}}},
                                  {{"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1}}, {"metallicFactor", 0.5}}}}});
  KeptMaterials const kept = keptMaterials(input.dump(), M::kNormal);
  EXPECT_EQ(json::parse(kept.materials[0]), json({{"name", "Odd"}}));
  EXPECT_EQ(json::parse(kept.materials[1]), json({{"pbrMetallicRoughness", {{"metallicFactor", 0.5}}}}));
  ASSERT_EQ(kept.warnings.size(), 2u);
  for (char const* bad : {"pbrMetallicRoughness", "alphaMode", "doubleSided", "emissiveFactor", "unknownKey", "KHR_x"})
    EXPECT_NE(kept.warnings[0].find(bad), std::string::npos) << bad << ": " << kept.warnings[0];
  EXPECT_NE(kept.warnings[1].find("pbrMetallicRoughness.baseColorFactor"), std::string::npos) << kept.warnings[1];
}

TEST(GltfMaterials, EachSlotIsWhereGltfReadsIt) {
  struct Case {
    M slot;
    json material;
  };
  json const tex = {{"index", 0}};
  Case const cases[] = {
      {M::kBaseColor, {{"pbrMetallicRoughness", {{"baseColorTexture", tex}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}}},
      {M::kNormal, {{"normalTexture", {{"index", 0}, {"scale", 1.0}}}, {"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}}},
      {M::kOcclusion, {{"occlusionTexture", {{"index", 0}, {"strength", 1.0}}}, {"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}}},
      {M::kMetallicRoughness, {{"pbrMetallicRoughness", {{"metallicRoughnessTexture", tex}, {"metallicFactor", 1.0}, {"roughnessFactor", 1.0}}}}},
      {M::kOrm, {{"occlusionTexture", {{"index", 0}, {"strength", 1.0}}},
                 {"pbrMetallicRoughness", {{"metallicRoughnessTexture", tex}, {"metallicFactor", 1.0}, {"roughnessFactor", 1.0}}}}},
      {M::kEmissive, {{"emissiveTexture", tex}, {"emissiveFactor", {1.0, 1.0, 1.0}},
                      {"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}}},
  };
  for (Case const& c : cases) {
    GltfWriteOptions o;
    o.material = c.slot;
    auto glb = writeGlb(triangleWithUv(), o);
    ASSERT_TRUE(glb.isOk()) << glb.status().toString();
    json const doc = docOf(*glb);
    ASSERT_EQ(doc["materials"].size(), 1u);
    EXPECT_EQ(doc["materials"][0], c.material) << doc["materials"][0].dump();
    EXPECT_EQ(doc["meshes"][0]["primitives"][0]["material"], 0);
    EXPECT_EQ(doc["textures"].size(), 1u);
  }
  // No slot and no input material: no material at all.
  auto bare = writeGlb(triangleWithUv(), {});
  ASSERT_TRUE(bare.isOk());
  EXPECT_FALSE(docOf(*bare).contains("materials"));
}

TEST(GltfMaterials, TheBakedSlotGoesIntoTheKeptMaterialAndItsExtensionsAreDeclared) {
  KeptMaterials const kept = keptMaterials(
      R"([{"name": "Glow", "pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1], "roughnessFactor": 0.2},
           "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2}}}])");
  LoadedMesh const source = oneMaterialTriangle();
  GltfWriteOptions o;
  o.input_materials = kept.materials;
  o.material = M::kBaseColor;
  auto glb = writeGlbWithScene(source.mesh, source, o);
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  json const doc = docOf(*glb);
  json const want = {{"name", "Glow"},
                     {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"roughnessFactor", 0.2}}},
                     {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 2}}}}}};
  EXPECT_EQ(doc["materials"][0], want) << doc["materials"][0].dump();
  EXPECT_EQ(doc["extensionsUsed"], json::array({"KHR_materials_emissive_strength"}));
  // Without a slot the kept material is still written, without textures.
  o.material = M::kNone;
  auto plain = writeGlbWithScene(source.mesh, source, o);
  ASSERT_TRUE(plain.isOk());
  json const pdoc = docOf(*plain);
  EXPECT_EQ(pdoc["materials"][0]["name"], "Glow");
  EXPECT_FALSE(pdoc.contains("textures"));
}

TEST(GltfMaterials, EveryPrimitiveOfASceneKeepsItsOwnMaterial) {
  // The test assets' scene: two instances of "Mushroom" (material Cap), one "Nefertiti" (Stone).
  std::string const bytes = testing::readFile(testing::assetPath("scene.glb"));
  ASSERT_FALSE(bytes.empty());
  auto loaded = loadGltf(bytes, "scene.glb");
  ASSERT_TRUE(loaded.isOk()) << loaded.status().toString();
  GltfWriteOptions o;
  o.material = M::kNormal;
  o.input_materials = keptMaterials(loaded->materials.materials_json).materials;
  auto glb = writeGlbWithScene(loaded->mesh, *loaded, o);
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  json const doc = docOf(*glb);
  ASSERT_EQ(doc["materials"].size(), 2u);
  std::vector<std::string> names;
  for (auto const& mesh : doc["meshes"])
    for (auto const& prim : mesh["primitives"]) names.push_back(doc["materials"][prim["material"].get<int>()]["name"]);
  EXPECT_EQ(names, (std::vector<std::string>{"Cap", "Cap", "Stone"}));
  for (auto const& mat : doc["materials"]) {
    EXPECT_EQ(mat["normalTexture"]["index"], 0);
    EXPECT_FALSE(mat["pbrMetallicRoughness"].contains("baseColorTexture"));
    EXPECT_TRUE(mat["pbrMetallicRoughness"].contains("baseColorFactor"));
  }
}

// One atlas per material (GltfWriteOptions::material_textures): each material's slot names its own
// texture, and slotImages reads back which image each primitive's slot samples; a material without
// its own textures keeps the shared ones.
TEST(GltfMaterials, EachMaterialCanNameItsOwnTextures) {
  std::string const bytes = testing::readFile(testing::assetPath("scene.glb"));
  auto loaded = loadGltf(bytes, "scene.glb");
  ASSERT_TRUE(loaded.isOk()) << loaded.status().toString();
  GltfWriteOptions o;
  o.input_materials = keptMaterials(loaded->materials.materials_json, M::kNormal).materials;
  o.material_textures = {{0, {{M::kNormal, "cap.png", ""}}}, {1, {{M::kNormal, "stone.png", ""}}}};
  auto glb = writeGlbWithScene(loaded->mesh, *loaded, o);
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  json const doc = docOf(*glb);
  ASSERT_EQ(doc["images"].size(), 2u);
  std::vector<std::string> uris;
  for (auto const& mesh : doc["meshes"])
    for (auto const& prim : mesh["primitives"]) {
      json const& mat = doc["materials"][prim["material"].get<int>()];
      uris.push_back(doc["images"][doc["textures"][mat["normalTexture"]["index"].get<int>()]["source"].get<int>()]["uri"]);
    }
  EXPECT_EQ(uris, (std::vector<std::string>{"cap.png", "cap.png", "stone.png"}));
  auto result = loadGltf(*glb, "result.glb");
  ASSERT_TRUE(result.isOk()) << result.status().toString();
  auto images = slotImages(*result, M::kNormal);
  ASSERT_TRUE(images.isOk()) << images.status().toString();
  ASSERT_EQ(images->size(), 3u);
  EXPECT_EQ(result->images[size_t((*images)[0])].uri, "cap.png");
  EXPECT_EQ(result->images[size_t((*images)[2])].uri, "stone.png");
  auto none = slotImages(*result, M::kEmissive);
  ASSERT_TRUE(none.isOk());
  EXPECT_EQ(*none, (std::vector<int>{-1, -1, -1}));
  // The input itself: both materials sample scene.png through their baseColorTexture.
  auto input = slotImages(*loaded, M::kBaseColor);
  ASSERT_TRUE(input.isOk());
  EXPECT_EQ(*input, (std::vector<int>{0, 0, 0}));
  // Only material 1 with a texture of its own: material 0 keeps the shared one.
  o.material = M::kNormal;
  o.texture_uri = "shared.png";
  o.material_textures = {{1, {{M::kNormal, "stone.png", ""}}}};
  auto mixed = writeGlbWithScene(loaded->mesh, *loaded, o);
  ASSERT_TRUE(mixed.isOk());
  auto reread = loadGltf(*mixed, "mixed.glb");
  ASSERT_TRUE(reread.isOk());
  auto mixed_images = slotImages(*reread, M::kNormal);
  ASSERT_TRUE(mixed_images.isOk());
  EXPECT_EQ(reread->images[size_t((*mixed_images)[0])].uri, "shared.png");
  EXPECT_EQ(reread->images[size_t((*mixed_images)[2])].uri, "stone.png");
}

// --uv keep: the input's textures of slots the bake does not fill still fit the kept UVs and are
// carried (KeptTextures): kept where the texture can be carried and samples TEXCOORD_0, with their
// KHR_texture_transform unless the UVs carry it already; the writer embeds their images after the
// baked texture, renumbers them and declares the transform.
TEST(GltfMaterials, UnderKeptUvsTheInputsOwnTexturesAreCarried) {
  json const input = json::array({{{"name", "Painted"},
                                   {"pbrMetallicRoughness",
                                    {{"baseColorTexture",
                                      {{"index", 0},
                                       {"extensions", {{"KHR_texture_transform", {{"scale", {2.0, 2.0}}}}}}}}}},
                                   {"normalTexture", {{"index", 1}, {"texCoord", 1}}},
                                   {"occlusionTexture", {{"index", 1}}},
                                   {"emissiveTexture", {{"index", 2}}}}});
  KeptTextures keep;
  keep.carriable = {1, 1, 0};  // texture 2's image is not at hand
  KeptMaterials const kept = keptMaterials(input.dump(), {M::kOcclusion}, true, &keep);
  ASSERT_EQ(kept.materials.size(), 1u);
  json const m = json::parse(kept.materials[0]);
  EXPECT_EQ(m["pbrMetallicRoughness"]["baseColorTexture"]["index"], 0);
  EXPECT_EQ(m["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"]["scale"],
            json::array({2.0, 2.0}));
  EXPECT_FALSE(m.contains("normalTexture"));    // TEXCOORD_1
  EXPECT_FALSE(m.contains("occlusionTexture"));  // the baked slot: the writer fills it
  EXPECT_FALSE(m.contains("emissiveTexture"));   // not carriable
  EXPECT_EQ(kept.textures, std::vector<int>{0});
  ASSERT_EQ(kept.warnings.size(), 1u);
  EXPECT_NE(kept.warnings[0].find("normalTexture (it samples another UV set"), std::string::npos) << kept.warnings[0];
  EXPECT_NE(kept.warnings[0].find("emissiveTexture (its image is not PNG or JPEG"), std::string::npos) << kept.warnings[0];
  // Quantized UVs the loader dequantized with this very transform: kept without it (the UVs carry
  // it); with another transform, or primitives that disagree, dropped with the reason.
  keep.applied.resize(1);
  keep.applied[0].transform = textureTransformMatrix({0, 0}, 0, {2, 2});
  json const applied = json::parse(keptMaterials(input.dump(), {M::kOcclusion}, true, &keep).materials[0]);
  EXPECT_EQ(applied["pbrMetallicRoughness"]["baseColorTexture"], json({{"index", 0}}));
  keep.applied[0].transform = textureTransformMatrix({0.5, 0}, 0, {2, 2});
  KeptMaterials const other = keptMaterials(input.dump(), {M::kOcclusion}, true, &keep);
  EXPECT_FALSE(json::parse(other.materials[0])["pbrMetallicRoughness"].contains("baseColorTexture"));
  EXPECT_NE(other.warnings[0].find("not the one the quantized UVs were dequantized with"), std::string::npos);
  keep.applied[0].mixed = true;
  EXPECT_NE(keptMaterials(input.dump(), {M::kOcclusion}, true, &keep).warnings[0].find("both dequantized and float UVs"),
            std::string::npos);
  // A transform onto another UV set is not TEXCOORD_0's.
  json on_set1 = input;
  on_set1[0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"]["texCoord"] = 1;
  KeptTextures plain;
  plain.carriable = {1, 1, 0};
  EXPECT_TRUE(keptMaterials(on_set1.dump(), {M::kOcclusion}, true, &plain).textures.empty());

  GltfWriteOptions o;
  o.material = M::kOcclusion;
  o.input_materials = kept.materials;
  o.carried_textures = {{0, 0, R"({"wrapS": 10497, "wrapT": 33648})", "\x89PNG painted", "image/png"}};
  LoadedMesh const source = oneMaterialTriangle();
  auto glb = writeGlbWithScene(source.mesh, source, o);
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  json doc;
  std::string bin;
  splitGlb(*glb, doc, bin);
  json const& out = doc["materials"][0];
  EXPECT_EQ(out["occlusionTexture"]["index"], 0);                   // baked
  EXPECT_EQ(out["pbrMetallicRoughness"]["baseColorTexture"]["index"], 1);  // carried, renumbered
  json const& texture = doc["textures"][1];
  EXPECT_EQ(doc["samplers"][texture["sampler"].get<int>()], json::parse(R"({"wrapS": 10497, "wrapT": 33648})"));
  json const& image = doc["images"][texture["source"].get<int>()];
  EXPECT_EQ(image["mimeType"], "image/png");
  json const& view = doc["bufferViews"][image["bufferView"].get<int>()];
  EXPECT_EQ(bin.substr(view.value("byteOffset", 0), view["byteLength"].get<size_t>()), "\x89PNG painted");
  EXPECT_EQ(doc["extensionsUsed"], json::array({"KHR_texture_transform"}));
}

}  // namespace
}  // namespace sigparam
