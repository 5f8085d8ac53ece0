// Compressed and quantized geometry (docs/FORMAT.md §1): KHR_draco_mesh_compression,
// EXT_meshopt_compression and KHR_mesh_quantization. Each form of the scene tests/assets makes
// loads to the triangles of the uncompressed scene, up to the codec's quantization and in any
// order; broken compressed data is INVALID_ARGUMENT naming the primitive; KHR_meshopt_compression
// is refused by name.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "gltf_test_util.h"
#include "mesh/gltf_draco.h"
#include "sigparam/mesh/gltf_pack.h"
#include "sigparam/mesh/mesh_io.h"

namespace sigparam {
namespace {

using testing::assetPath;
using testing::expectError;
using testing::expectSameTriangles;
using testing::json;
using testing::makeGlb;
using testing::readFile;
using testing::splitGlb;
using testing::unmatchedTriangles;

constexpr StatusCode kInvalid = StatusCode::kInvalidArgument;

LoadedMesh loadAsset(std::string const& name) {
  Result<LoadedMesh> r = loadMeshFile(assetPath(name));
  EXPECT_TRUE(r.isOk()) << name << ": " << r.status().toString();
  return r.isOk() ? std::move(r).value() : LoadedMesh{};
}

struct Form {
  char const* file;
  char const* what;
  char const* extension;  // the codec the file declares it needs
};

// The JSON document and BIN chunk of the GLB asset `name`.
void splitAsset(std::string const& name, json& doc, std::string& bin) {
  splitGlb(readFile(assetPath(name)), doc, bin);
}

// The JSON of a .gltf or .glb.
json documentOf(std::string const& bytes) {
  if (bytes.substr(0, 4) != "glTF") return json::parse(bytes);
  json doc;
  std::string bin;
  splitGlb(bytes, doc, bin);
  return doc;
}

class CompressedForm : public ::testing::TestWithParam<Form> {};

// The codecs' quantization: positions 14 bits (gltfpack: over the scene; Draco: over each mesh),
// normals 8 bits (gltfpack) or 10 (Draco), texcoords 12 bits. The tolerances are about twice the
// largest step: 2⁻¹³ of the scene's diagonal, 0.03 per normal component, 5·10⁻⁴ in UV.
TEST_P(CompressedForm, LoadsToTheTrianglesOfTheUncompressedScene) {
  LoadedMesh const plain = loadAsset("scene.gltf");
  LoadedMesh const form = loadAsset(GetParam().file);
  ASSERT_EQ(form.primitives.size(), 3u);
  double const diag = boundingBoxDiagonal(plain.mesh);
  expectSameTriangles(form.mesh, plain.mesh, diag / 8192, 0.03, 5e-4);
  // The file does need the codec (a plain copy would pass the comparison too).
  json const doc = documentOf(readFile(assetPath(GetParam().file)));
  EXPECT_NE(std::find(doc["extensionsRequired"].begin(), doc["extensionsRequired"].end(), GetParam().extension),
            doc["extensionsRequired"].end())
      << GetParam().file;
  // Materials per primitive, as in the scene.
  for (auto const& p : form.primitives) EXPECT_GE(p.material, 0);
  EXPECT_FALSE(form.materials.materials_json.empty());
}

INSTANTIATE_TEST_SUITE_P(
    Assets, CompressedForm,
    ::testing::Values(Form{"scene-draco.glb", "draco", "KHR_draco_mesh_compression"},
                      Form{"scene-meshopt.glb", "meshopt", "EXT_meshopt_compression"},
                      Form{"scene-meshopt-cc.glb", "meshopt_filters", "EXT_meshopt_compression"},
                      Form{"scene-meshopt.gltf", "meshopt_gltf", "EXT_meshopt_compression"},
                      Form{"scene-quantized.glb", "quantized", "KHR_mesh_quantization"},
                      Form{"scene-quantized-vpn.glb", "quantized_normalized", "KHR_mesh_quantization"}),
    [](auto const& info) { return std::string(info.param.what); });

// The comparison above sees what it must: the codec's error at a tolerance of 0, and a single
// triangle turned around at any tolerance.
TEST(CompressedForms, TheComparisonSeesQuantizationAndOrientation) {
  LoadedMesh const plain = loadAsset("scene.gltf");
  LoadedMesh const draco = loadAsset("scene-draco.glb");
  EXPECT_GT(unmatchedTriangles(draco.mesh, plain.mesh, 0, 0, 0), 0);
  EXPECT_EQ(unmatchedTriangles(plain.mesh, plain.mesh, 0, 0, 0), 0);
  Mesh turned = plain.mesh;
  std::swap(turned.F(7, 1), turned.F(7, 2));
  EXPECT_EQ(unmatchedTriangles(turned, plain.mesh, 1e-3, 1, 1), 1);
}

// gltfpack's dequantization: positions by the node transforms, TEXCOORD_0 by the
// KHR_texture_transform of the material's baseColorTexture, recorded per primitive.
TEST(Quantization, TexcoordsAreDequantizedByTheirMaterialsTextureTransform) {
  LoadedMesh const q = loadAsset("scene-quantized.glb");
  json doc;
  std::string bin;
  splitAsset("scene-quantized.glb", doc, bin);
  json const& t = doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"];
  Eigen::Matrix3d const& applied = q.primitives[0].texcoord_transform;
  EXPECT_EQ(applied(0, 0), t["scale"][0].get<double>());
  EXPECT_EQ(applied(1, 1), t["scale"][1].get<double>());
  EXPECT_EQ(applied(0, 2), t["offset"][0].get<double>());
  EXPECT_EQ(applied(1, 2), t["offset"][1].get<double>());
  // Without it the integer texcoords would sit in [0, 4095/65535]: the scene's are in [0.05, 0.95].
  EXPECT_NEAR(q.mesh.UV.minCoeff(), 0.05, 1e-3);
  EXPECT_NEAR(q.mesh.UV.maxCoeff(), 0.95, 1e-3);
  // A float TEXCOORD_0 is not transformed.
  EXPECT_TRUE(loadAsset("scene.glb").primitives[0].texcoord_transform.isIdentity());
}

// KHR_texture_transform's formula (on an integer TEXCOORD_0 of a file with KHR_mesh_quantization),
// uv' = T·R·S·(u, v, 1) with the extension's column-major GLSL
// rotation (x' = cos·x − sin·y, y' = sin·x + cos·y), worked by hand for a quarter turn: (1, 0) is
// scaled to (2, 0), turned to (0, 2), moved to (0.1, 2.2).
TEST(Quantization, TextureTransformIsOffsetRotationScale) {
  std::string bin;
  for (float x : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f}) testing::appendRaw(bin, x);
  for (uint8_t t : {0, 0, 255, 0, 0, 255, 255, 255}) testing::appendRaw(bin, t);  // (0,0) (1,0) (0,1) (1,1)
  for (uint16_t i : {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}) testing::appendRaw(bin, i);
  double const pi = std::acos(-1.0);
  json doc = {
      {"asset", {{"version", "2.0"}}},
      {"buffers", {{{"byteLength", bin.size()}}}},
      {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
                       {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 8}},
                       {{"buffer", 0}, {"byteOffset", 56}, {"byteLength", 24}}}},
      {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"},
                      {"min", {0, 0, 0}}, {"max", {1, 1, 1}}},
                     {{"bufferView", 1}, {"componentType", 5121}, {"normalized", true}, {"count", 4}, {"type", "VEC2"}},
                     {{"bufferView", 2}, {"componentType", 5123}, {"count", 12}, {"type", "SCALAR"}}}},
      {"images", {{{"uri", "data:image/png;base64,"}}}},
      {"textures", {{{"source", 0}}}},
      {"materials", {{{"pbrMetallicRoughness",
                       {{"baseColorTexture",
                         {{"index", 0},
                          {"extensions", {{"KHR_texture_transform",
                                           {{"offset", {0.1, 0.2}}, {"rotation", pi / 2}, {"scale", {2, 3}}}}}}}}}}}}},
      {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}}, {"indices", 2}, {"material", 0}}}}}}},
      {"extensionsUsed", {"KHR_texture_transform", "KHR_mesh_quantization"}}};
  Result<LoadedMesh> r = loadGltf(makeGlb(doc, bin), "t.glb");
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  Eigen::MatrixXd expected(4, 2);
  expected << 0.1, 0.2, 0.1, 2.2, -2.9, 0.2, -2.9, 2.2;  // (0,0) (1,0) (0,1) (1,1)
  EXPECT_LT((r->mesh.UV - expected).cwiseAbs().maxCoeff(), 1e-12) << r->mesh.UV;
  // A float TEXCOORD_0 under the same material is left as stored.
  json f = doc;
  std::string fbin = bin.substr(0, 48);
  for (float t : {0.f, 0.f, 1.f, 0.f, 0.f, 1.f, 1.f, 1.f}) testing::appendRaw(fbin, t);
  fbin += bin.substr(56);
  f["buffers"][0]["byteLength"] = fbin.size();
  f["bufferViews"][1]["byteLength"] = 32;
  f["bufferViews"][2]["byteOffset"] = 80;
  f["accessors"][1] = {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}};
  Result<LoadedMesh> plain = loadGltf(makeGlb(f, fbin), "f.glb");
  ASSERT_TRUE(plain.isOk()) << plain.status().toString();
  EXPECT_EQ(plain->mesh.UV(1, 0), 1.0);
  EXPECT_TRUE(plain->primitives[0].texcoord_transform.isIdentity());
  // So is an integer one of a file without KHR_mesh_quantization (the transform is the texture's).
  json u = doc;
  u["extensionsUsed"] = {"KHR_texture_transform"};
  Result<LoadedMesh> unquantized = loadGltf(makeGlb(u, bin), "u.glb");
  ASSERT_TRUE(unquantized.isOk()) << unquantized.status().toString();
  EXPECT_EQ(unquantized->mesh.UV(1, 0), 1.0);
}

TEST(Quantization, IntegerAttributesNeedTheExtension) {
  json doc;
  std::string bin;
  splitAsset("scene-quantized.glb", doc, bin);
  doc.erase("extensionsUsed");
  doc.erase("extensionsRequired");
  expectError(loadGltf(makeGlb(doc, bin), "q.glb"), kInvalid,
              {"q.glb: mesh 0 primitive 0:", "accessor", "not allowed for", "(without KHR_mesh_quantization)"});
}

// Draco: a bitstream that does not decode, or decodes to other counts than the accessors declare.
TEST(Draco, BrokenBitstreamsNameThePrimitive) {
  json doc;
  std::string bin;
  splitAsset("scene-draco.glb", doc, bin);
  json const& ext = doc["meshes"][1]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"];
  int const view = ext["bufferView"].get<int>();
  size_t const offset = doc["bufferViews"][view].value("byteOffset", size_t(0));
  size_t const length = doc["bufferViews"][view]["byteLength"].get<size_t>();
  std::string const where = "mesh 1 primitive 0: KHR_draco_mesh_compression bufferView " + std::to_string(view);
  {
    std::string broken = bin;
    for (size_t i = offset + length / 3; i < offset + length; ++i) broken[i] = char(0x5A);
    expectError(loadGltf(makeGlb(doc, broken), "d.glb"), kInvalid, {"d.glb: " + where + ": Draco"});
    std::string truncated = bin;
    json d = doc;
    d["bufferViews"][view]["byteLength"] = 10;
    expectError(loadGltf(makeGlb(d, truncated), "d.glb"), kInvalid, {"d.glb: " + where + ": Draco"});
  }
  {
    json d = doc;
    int const pos = d["meshes"][1]["primitives"][0]["attributes"]["POSITION"].get<int>();
    d["accessors"][pos]["count"] = d["accessors"][pos]["count"].get<int>() + 1;
    expectError(loadGltf(makeGlb(d, bin), "d.glb"), kInvalid, {where + ": decoded", "POSITION accessor", "count"});
  }
  {
    json d = doc;
    d["meshes"][1]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["attributes"]["NORMAL"] = 17;
    expectError(loadGltf(makeGlb(d, bin), "d.glb"), kInvalid, {where + ": no attribute of Draco id 17"});
  }
  {
    json d = doc;
    int const idx = d["meshes"][1]["primitives"][0]["indices"].get<int>();
    d["accessors"][idx]["count"] = 3;
    expectError(loadGltf(makeGlb(d, bin), "d.glb"), kInvalid,
                {where + ": the Draco header declares", "triangles, more than the 1 of the primitive's accessors"});
  }
}

// Draco sizes its tables by its header's counts: a 20-byte header asking for 319 million triangles
// (a libFuzzer finding: 3.8 GB for the corner table) is refused before Draco runs.
TEST(Draco, HeaderCountsBeyondTheAccessorsAreRefusedBeforeDecoding) {
  using sigparam::gltf::DracoLimits;
  using sigparam::gltf::dracoHeaderProblem;
  DracoLimits const limits{1000, 1000};
  // Bitstream 1.1, mesh, edgebreaker: uint32 counts, 0x13131313 triangles.
  std::string old("DRACO\x01\x01\x01\x01\x01\x01", 11);
  old += std::string("\x00", 1) + std::string(4, '\x01') + std::string(4, '\x01') + std::string(4, '\x13') + "\x01" +
         std::string(8, '\x01');
  EXPECT_NE(dracoHeaderProblem(old, limits).find("declares 320017171 triangles"), std::string::npos)
      << dracoHeaderProblem(old, limits);
  // Bitstream 2.2, sequential: varint counts.
  std::string seq("DRACO\x02\x02\x01\x00\x00\x00", 11);
  EXPECT_NE(dracoHeaderProblem(seq + "\xff\xff\xff\x0f\x03", limits).find("declares 33554431 triangles"), std::string::npos);
  EXPECT_EQ(dracoHeaderProblem(seq + "\x10\x20", limits), "");  // 16 triangles, 32 points
  EXPECT_NE(dracoHeaderProblem(seq + "\x10\xff\x7f", limits).find("vertices"), std::string::npos);
  EXPECT_NE(dracoHeaderProblem(seq + "\x10", limits).find("truncated"), std::string::npos);
  EXPECT_NE(dracoHeaderProblem(std::string("DRACO\x02\x02\x00\x00\x00\x00", 11), limits).find("not a triangular mesh"),
            std::string::npos);
  EXPECT_NE(dracoHeaderProblem("GLTF", limits).find("not a Draco bitstream"), std::string::npos);
  // Metadata is skipped: one attribute element and the file element, each with one entry.
  std::string meta("DRACO\x02\x02\x01\x00\x00\x80", 11);
  meta += std::string("\x01\x00", 2) + std::string("\x01\x01k\x01v\x00", 6) + std::string("\x01\x01k\x01v\x00", 6) + "\x10\x20";
  EXPECT_EQ(dracoHeaderProblem(meta, limits), "");
  // A second libFuzzer finding: bitstream 1.1 with the metadata flag set, whose counts are huge when
  // read without a metadata section (as a decoder may for that version). Every reading is held.
  for (char const* seed : {"draco-oom-header.bin", "draco-oom-metadata.bin"}) {
    std::string const bytes = readFile(std::string(SIGPARAM_TEST_DATA_DIR) + "/../fuzz/seeds/" + seed);
    ASSERT_GT(bytes.size(), 1u) << seed;
    EXPECT_NE(dracoHeaderProblem(bytes.substr(1), limits).find("declares"), std::string::npos)  // byte 0: the fuzz selector
        << seed << ": " << dracoHeaderProblem(bytes.substr(1), limits);
  }
  // Every compressed primitive of the test scene passes its own accessors' counts.
  EXPECT_TRUE(loadGltf(readFile(assetPath("scene-draco.glb")), "scene-draco.glb").isOk());
}

// EXT_meshopt_compression: compressed bytes that do not decode, and views whose shape is wrong.
TEST(Meshopt, BrokenViewsNameThePrimitive) {
  json doc;
  std::string bin;
  splitAsset("scene-meshopt-cc.glb", doc, bin);
  // View 2 holds the POSITIONs of both meshes (gltfpack's layout).
  int const pos = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>();
  int const view = doc["accessors"][pos]["bufferView"].get<int>();
  json const& m = doc["bufferViews"][view]["extensions"]["EXT_meshopt_compression"];
  size_t const offset = m.value("byteOffset", size_t(0));
  std::string const where = "mesh 0 primitive 0: POSITION accessor " + std::to_string(pos) + ": bufferView " +
                            std::to_string(view) + ": EXT_meshopt_compression";
  {
    std::string broken = bin;
    broken[offset] = char(0x00);  // not the vertex codec's header byte
    expectError(loadGltf(makeGlb(doc, broken), "m.glb"), kInvalid, {"m.glb: " + where, "do not decode"});
    json d = doc;
    d["bufferViews"][view]["extensions"]["EXT_meshopt_compression"]["byteLength"] = 7;
    expectError(loadGltf(makeGlb(d, bin), "m.glb"), kInvalid, {"m.glb: " + where, "do not decode"});
  }
  auto withExt = [&](char const* key, json value) {
    json d = doc;
    d["bufferViews"][view]["extensions"]["EXT_meshopt_compression"][key] = value;
    return makeGlb(d, bin);
  };
  std::string const shape = "bufferView " + std::to_string(view) + ": EXT_meshopt_compression: ";
  expectError(loadGltf(withExt("byteStride", 6), "m.glb"), kInvalid, {shape + "byteStride 6 not allowed"});
  expectError(loadGltf(withExt("mode", "POINTS"), "m.glb"), kInvalid, {shape + "unknown mode 'POINTS'"});
  expectError(loadGltf(withExt("mode", "TRIANGLES"), "m.glb"), kInvalid,
              {shape + "byteStride 8 not allowed with mode TRIANGLES and filter NONE"});
  expectError(loadGltf(withExt("count", 3), "m.glb"), kInvalid, {shape + "count 3 × byteStride 8 is not the view's byteLength"});
  expectError(loadGltf(withExt("buffer", 9), "m.glb"), kInvalid, {shape + "missing buffer 9"});
}

// The counts a compressed file declares are held to the loader's limits before anything is decoded.
TEST(CompressedForms, DeclaredCountsBeyondTheLimitsAreRefusedBeforeDecoding) {
  GltfLoadOptions small;
  small.max_vertices = 100;
  expectError(loadGltf(readFile(assetPath("scene-draco.glb")), "d.glb", small), StatusCode::kResourceExhausted,
              {"mesh 0 primitive 0: KHR_draco_mesh_compression", "more than max_vertices 100"});
  expectError(loadGltf(readFile(assetPath("scene-meshopt-cc.glb")), "m.glb", small), StatusCode::kResourceExhausted,
              {"EXT_meshopt_compression: count 799 is more than the limit 100 (max_vertices)"});
}

// The fallback buffer gltfpack declares (no data, larger than the BIN chunk) is never filled from
// the BIN chunk; a view into it that is not compressed has no bytes to read.
TEST(Meshopt, FallbackBufferHoldsNoData) {
  json doc;
  std::string bin;
  splitAsset("scene-meshopt.glb", doc, bin);
  ASSERT_EQ(doc["buffers"].size(), 2u);
  EXPECT_GT(doc["buffers"][1]["byteLength"].get<size_t>(), bin.size());
  EXPECT_TRUE(doc["buffers"][1]["extensions"]["EXT_meshopt_compression"]["fallback"].get<bool>());
  int const pos = doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>();
  int const view = doc["accessors"][pos]["bufferView"].get<int>();
  doc["bufferViews"][view].erase("extensions");
  expectError(loadGltf(makeGlb(doc, bin), "m.glb"), kInvalid,
              {"bufferView " + std::to_string(view), "past the end of buffer 1 (0 bytes)"});
}

TEST(Meshopt, TheNewerKhrCodecIsRefusedByName) {
  json doc;
  std::string bin;
  splitAsset("scene-meshopt.glb", doc, bin);
  json required = doc;
  required["extensionsRequired"].push_back("KHR_meshopt_compression");
  expectError(loadGltf(makeGlb(required, bin), "k.glb"), kInvalid,
              {"k.glb: requires unsupported extension KHR_meshopt_compression", "meshoptimizer 0.18"});
  json on_view = doc;
  json& v = on_view["bufferViews"][1]["extensions"];
  v["KHR_meshopt_compression"] = v["EXT_meshopt_compression"];
  v.erase("EXT_meshopt_compression");
  expectError(loadGltf(makeGlb(on_view, bin), "k.glb"), kInvalid,
              {"k.glb: bufferView 1: KHR_meshopt_compression is not supported"});
}

// The packer keeps compressed files as they are: their views and extensions stay, so the packed
// .gltf loads to the same surface as its GLB form.
TEST(Meshopt, PackedGltfLoadsLikeItsGlb) {
  Result<std::string> packed = packGltf(readFile(assetPath("scene-meshopt.gltf")), assetPath(""), "scene-meshopt.gltf");
  ASSERT_TRUE(packed.isOk()) << packed.status().toString();
  Result<LoadedMesh> a = loadGltf(*packed, "packed.glb");
  ASSERT_TRUE(a.isOk()) << a.status().toString();
  LoadedMesh const b = loadAsset("scene-meshopt.gltf");
  EXPECT_EQ(a->mesh.V, b.mesh.V);
  EXPECT_EQ(a->mesh.F, b.mesh.F);
  EXPECT_EQ(a->mesh.UV, b.mesh.UV);
}

}  // namespace
}  // namespace sigparam
