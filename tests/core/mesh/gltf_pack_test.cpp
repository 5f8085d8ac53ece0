// packGltf (mesh/gltf_pack.h): a glTF and the files it names in one self-contained GLB, which loads
// to the same surface, materials and hierarchy as the files it came from.
#include "sigparam/mesh/gltf_pack.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "gltf_test_util.h"
#include "sigparam/mesh/mesh_io.h"

namespace sigparam {
namespace {

namespace fs = std::filesystem;
using testing::assetPath;
using testing::expectError;
using testing::json;
using testing::makeGlb;
using testing::readFile;
using testing::splitGlb;

// Every string value of j, recursively.
void strings(json const& j, std::vector<std::string>& out) {
  if (j.is_string()) out.push_back(j.get<std::string>());
  if (j.is_structured())
    for (auto const& x : j) strings(x, out);
}

LoadedMesh load(std::string const& bytes, std::string const& base_dir = "") {
  MeshLoadOptions o;
  o.gltf.load_images = true;
  o.gltf.base_dir = base_dir;
  Result<LoadedMesh> r = loadMeshBytes(bytes, "scene.gltf", o);
  EXPECT_TRUE(r.isOk()) << r.status().toString();
  return r.isOk() ? std::move(r).value() : LoadedMesh{};
}

void expectSameLoad(LoadedMesh const& a, LoadedMesh const& b) {
  EXPECT_EQ(a.mesh.V, b.mesh.V);
  EXPECT_EQ(a.mesh.F, b.mesh.F);
  EXPECT_EQ(a.mesh.UV, b.mesh.UV);
  EXPECT_EQ(a.mesh.attributes, b.mesh.attributes);
  EXPECT_EQ(a.mesh.face_primitive, b.mesh.face_primitive);
  EXPECT_EQ(a.warnings, b.warnings);
  ASSERT_EQ(a.primitives.size(), b.primitives.size());
  for (size_t p = 0; p < a.primitives.size(); ++p) {
    EXPECT_EQ(a.primitives[p].material, b.primitives[p].material);
    EXPECT_EQ(a.primitives[p].node, b.primitives[p].node);
    EXPECT_EQ(a.primitives[p].world, b.primitives[p].world);
  }
  ASSERT_EQ(a.scene.nodes.size(), b.scene.nodes.size());
  for (size_t n = 0; n < a.scene.nodes.size(); ++n) {
    EXPECT_EQ(a.scene.nodes[n].name, b.scene.nodes[n].name);
    EXPECT_EQ(a.scene.nodes[n].rotation, b.scene.nodes[n].rotation);
    EXPECT_EQ(a.scene.nodes[n].children, b.scene.nodes[n].children);
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (size_t i = 0; i < a.images.size(); ++i) {
    EXPECT_EQ(a.images[i].bytes, b.images[i].bytes);
    EXPECT_FALSE(a.images[i].bytes.empty());
  }
}

TEST(GltfPack, GltfWithItsFilesBecomesOneGlbThatLoadsTheSame) {
  std::string const text = readFile(assetPath("scene.gltf"));
  Result<std::string> packed = packGltf(text, assetPath(""), "scene.gltf");
  ASSERT_TRUE(packed.isOk()) << packed.status().toString();
  ASSERT_GE(packed->size(), 12u);
  EXPECT_EQ(packed->substr(0, 4), "glTF");
  // No URI is left: the GLB needs no other file.
  json doc;
  std::string bin;
  splitGlb(*packed, doc, bin);
  std::vector<std::string> values;
  strings(doc, values);
  for (auto const& v : values) EXPECT_EQ(v.find("scene."), std::string::npos) << v;
  EXPECT_FALSE(doc["buffers"][0].contains("uri"));
  EXPECT_EQ(doc["images"][0]["mimeType"], "image/png");
  EXPECT_EQ(doc["bufferViews"].size(), json::parse(text)["bufferViews"].size() + 1);  // + the image
  // The buffer's bytes are there unchanged, the image after them.
  std::string const scene_bin = readFile(assetPath("scene.bin"));
  EXPECT_EQ(bin.substr(0, scene_bin.size()), scene_bin);
  LoadedMesh const from_files = load(text, assetPath(""));
  LoadedMesh const from_glb = load(*packed);  // no folder: self-contained
  expectSameLoad(from_glb, from_files);
  EXPECT_EQ(from_glb.images[0].bytes, readFile(assetPath("scene.png")));
}

TEST(GltfPack, SelfContainedBytesComeBackUnchanged) {
  for (char const* name : {"scene.glb", "scene-embedded.gltf"}) {
    std::string const bytes = readFile(assetPath(name));
    Result<std::string> packed = packGltf(bytes, "", name);  // no folder needed: nothing to read
    ASSERT_TRUE(packed.isOk()) << name << ": " << packed.status().toString();
    EXPECT_EQ(*packed, bytes) << name;
  }
}

// A GLB may name files too (here its image): they join its BIN chunk after its own bytes.
TEST(GltfPack, GlbNamingAFile) {
  json doc;
  std::string bin;
  splitGlb(readFile(assetPath("scene.glb")), doc, bin);
  doc["images"][0] = {{"uri", "scene.png"}};
  std::string const glb = makeGlb(doc, bin);
  Result<std::string> packed = packGltf(glb, assetPath(""), "scene.glb");
  ASSERT_TRUE(packed.isOk()) << packed.status().toString();
  json out;
  std::string out_bin;
  splitGlb(*packed, out, out_bin);
  EXPECT_EQ(out_bin.substr(0, bin.size()), bin);
  expectSameLoad(load(*packed), load(glb, assetPath("")));
}

// Buffers of data: URIs stay and are renumbered after buffer 0; the views follow their buffers.
TEST(GltfPack, DataUriBuffersStayBesideTheBinChunk) {
  json doc = json::parse(readFile(assetPath("scene.gltf")));
  std::string const scene_bin = readFile(assetPath("scene.bin"));
  // buffer 0 = a data: URI of the same bytes, buffer 1 = the file; views alternate between them.
  doc["buffers"] = json::array(
      {{{"uri", "data:application/octet-stream;base64," + testing::base64(scene_bin)}, {"byteLength", scene_bin.size()}},
       {{"uri", "scene.bin"}, {"byteLength", scene_bin.size()}}});
  for (size_t v = 0; v < doc["bufferViews"].size(); ++v) doc["bufferViews"][v]["buffer"] = v % 2;
  std::string const text = doc.dump();
  Result<std::string> packed = packGltf(text, assetPath(""), "scene.gltf");
  ASSERT_TRUE(packed.isOk()) << packed.status().toString();
  json out;
  std::string bin;
  splitGlb(*packed, out, bin);
  ASSERT_EQ(out["buffers"].size(), 2u);
  EXPECT_FALSE(out["buffers"][0].contains("uri"));
  EXPECT_EQ(out["buffers"][1]["uri"], doc["buffers"][0]["uri"]);
  EXPECT_EQ(out["bufferViews"][0]["buffer"], 1);
  EXPECT_EQ(out["bufferViews"][1]["buffer"], 0);
  expectSameLoad(load(*packed), load(text, assetPath("")));
}

TEST(GltfPack, MalformedInputIsRefused) {
  expectError(packGltf("", "", "x.gltf"), StatusCode::kInvalidArgument, {"x.gltf", "empty input"});
  expectError(packGltf("not json", "", "x.gltf"), StatusCode::kInvalidArgument, {"x.gltf", "not glTF"});
  json doc = json::parse(readFile(assetPath("scene.gltf")));
  doc["buffers"][0]["byteLength"] = -1;
  expectError(packGltf(doc.dump(), assetPath(""), "x.gltf"), StatusCode::kInvalidArgument,
              {"x.gltf: buffer 0", "byteLength"});
  // Without a folder no file may be read.
  expectError(packGltf(readFile(assetPath("scene.gltf")), "", "x.gltf"), StatusCode::kInvalidArgument,
              {"x.gltf: buffer 0: external URI 'scene.bin' refused"});
}

}  // namespace
}  // namespace sigparam
