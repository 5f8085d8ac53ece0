#include "sigparam/mesh/gltf_io.h"

#include <dlfcn.h>
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cmath>
#include <limits>

#include "gltf_test_util.h"
#include "sigparam/mesh/mesh_io.h"
#include "sigparam/mesh/topology.h"

namespace sigparam {
namespace {

using testing::appendRaw;
using testing::base64;
using testing::dataPath;
using testing::expectError;
using testing::getU32;
using testing::json;
using testing::makeGlb;
using testing::putU32;
using testing::readFile;
using testing::splitGlb;
using testing::tetrahedron;

constexpr StatusCode kInvalid = StatusCode::kInvalidArgument;

// libdraco.a holds a copy of tinygltf (its transcoder's, another version); core/CMakeLists.txt links
// it so that none of that copy is taken. The tinygltf code this process runs is libtinygltf.so's.
TEST(GltfIo, TinygltfCodeIsLibtinygltfs) {
  Dl_info info{};
  ASSERT_NE(dladdr(reinterpret_cast<void*>(&tinygltf::DecodeDataURI), &info), 0);
  ASSERT_NE(info.dli_fname, nullptr);
  EXPECT_NE(std::string(info.dli_fname).find("libtinygltf.so"), std::string::npos) << info.dli_fname;
}

// ------------------------------------------------------------------------------- bundled models

struct Bundled {
  char const* file;
  int vertices;
  int faces;
};

class BundledGlb : public ::testing::TestWithParam<Bundled> {};

TEST_P(BundledGlb, LoadsWithDocumentedCountsAndIsManifold) {
  Bundled const b = GetParam();
  std::string const bytes = readFile(dataPath(b.file));
  ASSERT_FALSE(bytes.empty()) << b.file;
  Result<LoadedMesh> r = loadMeshBytes(bytes, b.file);  // loaded and repaired, as a bake does
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  Mesh const& m = r->mesh;
  EXPECT_EQ(m.numVertices(), b.vertices);
  EXPECT_EQ(m.numFaces(), b.faces);
  EXPECT_FALSE(m.hasUV());
  ASSERT_TRUE(m.hasAttribute("NORMAL"));
  EXPECT_EQ(m.attributes.at("NORMAL").cols(), 3);
  EXPECT_NEAR(m.attributes.at("NORMAL").row(0).norm(), 1.0, 1e-6);
  EXPECT_EQ(static_cast<int>(m.face_primitive.size()), b.faces);
  ASSERT_EQ(r->primitives.size(), 1u);
  EXPECT_EQ(r->primitives[0].node, 0);
  EXPECT_EQ(r->repair.zero_area_faces, 0);
  EXPECT_EQ(r->repair.non_manifold_edges, 0);
  EXPECT_EQ(r->repair.seam_vertices, 0);  // "every vertex unique"
  FaceAdjacency adj = faceAdjacency(m);
  EXPECT_EQ(adj.non_manifold_edges, 0);
  int components = 0;
  faceComponents(adj, &components);
  EXPECT_EQ(components, 1);
}

INSTANTIATE_TEST_SUITE_P(
    Data, BundledGlb,
    ::testing::Values(Bundled{"lion-head-high.glb", 8356, 16674}, Bundled{"lion-head-low.glb", 1500, 2962},
                      Bundled{"mushroom-high.glb", 2337, 4608}, Bundled{"mushroom-low.glb", 500, 934},
                      Bundled{"nefertiti-high.glb", 4565, 8992}, Bundled{"nefertiti-low.glb", 299, 562},
                      Bundled{"fandisk-high.glb", 103570, 207136},
                      Bundled{"fandisk-low.glb", 6475, 12946}),
    [](auto const& info) {
      std::string n = info.param.file;
      n = n.substr(0, n.find('.'));
      for (char& c : n)
        if (c == '-') c = '_';
      return n;
    });

TEST(GltfIo, BundledBoundaryEdgesMatchReadme) {
  Result<LoadedMesh> r = loadGltf(readFile(dataPath("nefertiti-low.glb")), "nefertiti-low.glb");
  ASSERT_TRUE(r.isOk());
  EXPECT_EQ(faceAdjacency(r->mesh).boundary_edges, 34);
  Result<LoadedMesh> f = loadGltf(readFile(dataPath("fandisk-low.glb")), "fandisk-low.glb");
  ASSERT_TRUE(f.isOk());
  EXPECT_EQ(faceAdjacency(f->mesh).boundary_edges, 0);
  EXPECT_NEAR(boundingBoxDiagonal(f->mesh), 1.452, 5e-4);
}

// ------------------------------------------------------------------------------- round trip

TEST(GltfIo, RoundTripWriteThenLoadIsExact) {
  Result<LoadedMesh> src = loadGltf(readFile(dataPath("lion-head-low.glb")), "lion-head-low.glb");
  ASSERT_TRUE(src.isOk());
  Mesh m = src->mesh;
  int const nv = m.numVertices();
  m.UV.resize(nv, 2);
  Eigen::MatrixXd color(nv, 4), signal(nv, 1);
  for (int v = 0; v < nv; ++v) {
    // Values exactly representable in float32 (binary fractions).
    m.UV.row(v) << (v % 97) / 128.0, (v % 89) / 128.0;
    color.row(v) << v % 3 / 2.0, v % 5 / 4.0, 0.25, 1.0;
    signal(v, 0) = (v % 1001) / 1024.0 - 0.5;
  }
  m.attributes["COLOR_0"] = color;
  m.attributes["_SIGNAL"] = signal;
  GltfWriteOptions wo;
  wo.asset_extras_json = R"({"signal":{"kind":"normal","lo":[-1,-1,-1],"hi":[1,1,1]}})";
  wo.material = GltfWriteOptions::Material::kBaseColor;
  Result<std::string> glb = writeGlb(m, wo);
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  EXPECT_EQ(glb->size() % 4, 0u);
  EXPECT_EQ(getU32(*glb, 8), glb->size());

  Result<LoadedMesh> back = loadGltf(*glb, "roundtrip.glb");
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  Mesh const& b = back->mesh;
  EXPECT_TRUE(b.V == m.V);
  EXPECT_TRUE(b.F == m.F);
  EXPECT_TRUE(b.UV == m.UV) << (b.UV - m.UV).cwiseAbs().maxCoeff() << " " << b.UV.rows();
  ASSERT_EQ(b.attributes.size(), 3u);
  EXPECT_TRUE(b.attributes.at("NORMAL") == m.attributes.at("NORMAL"));
  EXPECT_TRUE(b.attributes.at("COLOR_0") == color);
  EXPECT_TRUE(b.attributes.at("_SIGNAL") == signal);
  EXPECT_EQ(back->generator, "sigparam");
  EXPECT_EQ(json::parse(back->asset_extras_json), json::parse(wo.asset_extras_json));
  ASSERT_EQ(back->images.size(), 1u);
  EXPECT_EQ(back->images[0].uri, "texture.png");
  EXPECT_EQ(back->primitives[0].material, 0);

  // The JSON carries what the glTF validator checks: POSITION min/max, targets, byteLength.
  json doc;
  std::string bin;
  splitGlb(*glb, doc, bin);
  EXPECT_EQ(doc["buffers"][0]["byteLength"].get<size_t>(), bin.size());
  auto const& pos = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>()];
  EXPECT_DOUBLE_EQ(pos["min"][0].get<double>(), m.V.col(0).minCoeff());
  EXPECT_DOUBLE_EQ(pos["max"][2].get<double>(), m.V.col(2).maxCoeff());
  for (auto const& v : doc["bufferViews"]) {
    EXPECT_TRUE(v.contains("target"));
    EXPECT_EQ(v["byteOffset"].get<size_t>() % 4, 0u);
  }
}

// Further UV sets (TEXCOORD_1, the set a textureInfo's texCoord 1 samples) are kept as attributes
// of their name; TEXCOORD_0 stays the mesh's UV. The GLB is sigparam's own with the attribute renamed.
TEST(GltfIo, FurtherTexcoordSetsAreKeptByName) {
  Mesh m = tetrahedron();
  m.UV.resize(m.numVertices(), 2);
  Eigen::MatrixXd second(m.numVertices(), 2);
  for (int v = 0; v < m.numVertices(); ++v) {
    m.UV.row(v) << v / 8.0, 0.5;
    second.row(v) << 0.25, v / 16.0;
  }
  m.attributes["_UV1"] = second;
  Result<std::string> glb = writeGlb(m);
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  json doc;
  std::string bin;
  splitGlb(*glb, doc, bin);
  json& attributes = doc["meshes"][0]["primitives"][0]["attributes"];
  attributes["TEXCOORD_1"] = attributes["_UV1"];
  attributes.erase("_UV1");
  Result<LoadedMesh> back = loadGltf(makeGlb(doc, bin), "two-sets.glb");
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  ASSERT_TRUE(back->mesh.hasAttribute("TEXCOORD_1"));
  EXPECT_TRUE(back->mesh.attributes.at("TEXCOORD_1") == second);
  EXPECT_TRUE(back->mesh.UV == m.UV);
  EXPECT_FALSE(back->mesh.hasAttribute("_UV1"));
}

TEST(GltfIo, WriteEmbedsPngAndLoadImagesReturnsItsBytes) {
  Mesh m = tetrahedron();
  m.UV = MatrixX2d::Zero(4, 2);
  GltfWriteOptions wo;
  wo.material = GltfWriteOptions::Material::kBaseColor;
  wo.embedded_png = std::string("\x89PNG\r\n\x1a\n", 8) + "not really a png";
  Result<std::string> glb = writeGlb(m, wo);
  ASSERT_TRUE(glb.isOk());
  GltfLoadOptions lo;
  lo.load_images = true;
  Result<LoadedMesh> r = loadGltf(*glb, "t.glb", lo);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  ASSERT_EQ(r->images.size(), 1u);
  EXPECT_EQ(r->images[0].mime_type, "image/png");
  EXPECT_EQ(r->images[0].bytes, wo.embedded_png);
  // Without load_images the bytes are not read.
  Result<LoadedMesh> r2 = loadGltf(*glb, "t.glb");
  ASSERT_TRUE(r2.isOk());
  EXPECT_TRUE(r2->images[0].bytes.empty());
}

// A tangent-space normal map's material: normalTexture (scale 1) on the embedded PNG, TANGENT as a
// VEC4 stream that reads back as written.
TEST(GltfIo, NormalTextureMaterialAndTangentsRoundTrip) {
  Mesh m = tetrahedron();
  m.UV = MatrixX2d::Zero(4, 2);
  m.attributes["NORMAL"] = Eigen::MatrixXd::Zero(4, 3);
  m.attributes["NORMAL"].col(2).setOnes();
  Eigen::MatrixXd t = Eigen::MatrixXd::Zero(4, 4);
  t.col(0).setOnes();
  t(1, 3) = 1;
  t(0, 3) = t(2, 3) = t(3, 3) = -1;
  m.attributes["TANGENT"] = t;
  GltfWriteOptions wo;
  wo.material = GltfWriteOptions::Material::kNormal;
  wo.embedded_png = std::string("\x89PNG\r\n\x1a\n", 8) + "bytes";
  Result<std::string> glb = writeGlb(m, wo);
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  json doc;
  std::string bin;
  splitGlb(*glb, doc, bin);
  ASSERT_EQ(doc["materials"].size(), 1u);
  EXPECT_EQ(doc["materials"][0]["normalTexture"], json({{"index", 0}, {"scale", 1.0}}));
  EXPECT_FALSE(doc["materials"][0]["pbrMetallicRoughness"].contains("baseColorTexture"));
  EXPECT_EQ(doc["images"][0]["mimeType"], "image/png");
  EXPECT_TRUE(doc["images"][0].contains("bufferView"));
  auto const& acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["TANGENT"].get<size_t>()];
  EXPECT_EQ(acc["type"], "VEC4");
  Result<LoadedMesh> back = loadGltf(*glb, "t.glb");
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  EXPECT_TRUE(back->mesh.attributes.at("TANGENT") == t);
  // TANGENT without NORMAL is refused (glTF renders such a mesh flat and ignores TANGENT).
  m.attributes.erase("NORMAL");
  expectError(writeGlb(m, wo), kInvalid, {"TANGENT needs NORMAL"});
}

TEST(GltfIo, WriteRejectsBadMeshes) {
  Mesh m = tetrahedron();
  m.F(0, 0) = 9;
  expectError(writeGlb(m), kInvalid, {"out of range"});
  Mesh e;
  expectError(writeGlb(e), kInvalid, {"no faces"});
  Mesh t = tetrahedron();
  t.attributes["_WIDE"] = Eigen::MatrixXd::Zero(4, 5);
  expectError(writeGlb(t), kInvalid, {"_WIDE", "columns"});
  GltfWriteOptions wo;
  wo.asset_extras_json = "{oops";
  expectError(writeGlb(tetrahedron(), wo), kInvalid, {"asset_extras_json"});
}

// ------------------------------------------------------------------------------- malformed input

class Malformed : public ::testing::Test {
 protected:
  void SetUp() override {
    Result<std::string> g = writeGlb(tetrahedron());
    ASSERT_TRUE(g.isOk());
    glb_ = *g;
    splitGlb(glb_, doc_, bin_);
    ASSERT_TRUE(loadGltf(glb_, "model.glb").isOk());
  }
  int accessorOf(char const* attr) const {
    auto const& p = doc_["meshes"][0]["primitives"][0];
    return attr ? p["attributes"][attr].get<int>() : p["indices"].get<int>();
  }
  size_t binOffsetOf(int accessor) const {
    int const view = doc_["accessors"][accessor]["bufferView"].get<int>();
    return doc_["bufferViews"][view]["byteOffset"].get<size_t>();
  }
  Result<LoadedMesh> load(json const& doc, std::string const& bin, GltfLoadOptions const& o = {}) {
    return loadGltf(makeGlb(doc, bin), "model.glb", o);
  }
  std::string glb_;
  json doc_;
  std::string bin_;
};

TEST_F(Malformed, EmptyInput) { expectError(loadGltf("", "model.glb"), kInvalid, {"model.glb", "empty input"}); }

TEST_F(Malformed, NotGltfAtAll) {
  expectError(loadGltf("hello world, this is not a model", "model.glb"), kInvalid, {"not glTF"});
  expectError(loadGltf("{\"asset\": ", "model.gltf"), kInvalid, {"not glTF", "JSON parse error"});
  expectError(loadGltf("[1, 2, 3]", "model.gltf"), kInvalid, {"not glTF"});
  expectError(loadGltf("{\"meshes\": []}", "model.gltf"), kInvalid, {"'asset'"});
}

TEST_F(Malformed, TruncatedGlb) {
  expectError(loadGltf(glb_.substr(0, glb_.size() - 10), "model.glb"), kInvalid,
              {"model.glb", "truncated GLB", std::to_string(glb_.size())});
  expectError(loadGltf(glb_.substr(0, 7), "model.glb"), kInvalid, {"truncated GLB"});
}

TEST_F(Malformed, BadChunkLength) {
  std::string g = glb_;
  putU32(g, 12, uint32_t(g.size()));  // JSON chunk longer than the file
  expectError(loadGltf(g, "model.glb"), kInvalid, {"bad GLB chunk length", "chunk 0"});
  std::string h = glb_;
  uint32_t const jl = getU32(h, 12);
  putU32(h, 20 + jl, uint32_t(bin_.size() + 8));  // BIN chunk past the end
  expectError(loadGltf(h, "model.glb"), kInvalid, {"bad GLB chunk length", "chunk 1"});
}

TEST_F(Malformed, BadTotalLength) {
  std::string g = glb_ + std::string(8, '\0');  // header still declares the old length
  expectError(loadGltf(g, "model.glb"), kInvalid, {"bad GLB total length"});
  std::string h = glb_;
  putU32(h, 4, 1);
  expectError(loadGltf(h, "model.glb"), kInvalid, {"GLB version 1"});
}

TEST_F(Malformed, TwoGigabyteDeclaredLength) {
  std::string g = glb_;
  putU32(g, 8, 0x80000000u);
  expectError(loadGltf(g, "model.glb"), kInvalid, {"truncated GLB", "2147483648"});
  std::string h = glb_;
  putU32(h, 12, 0x80000000u);
  expectError(loadGltf(h, "model.glb"), kInvalid, {"bad GLB chunk length", "2147483648"});
}

TEST_F(Malformed, IndicesOutOfRange) {
  std::string bin = bin_;
  int const acc = accessorOf(nullptr);
  size_t const off = binOffsetOf(acc) + 4 * 4;  // face 1, corner 1
  putU32(bin, off, 812);
  expectError(load(doc_, bin), kInvalid,
              {"model.glb: mesh 0 primitive 0: indices accessor " + std::to_string(acc) +
               ": index 812 out of range (vertex count 4)"});
}

TEST_F(Malformed, AccessorPastItsBufferView) {
  json d = doc_;
  int const acc = accessorOf("POSITION");
  d["accessors"][acc]["count"] = 5;
  expectError(load(d, bin_), kInvalid,
              {"POSITION accessor " + std::to_string(acc), "past the end of bufferView"});
  json e = doc_;
  e["accessors"][acc]["byteOffset"] = 8;
  expectError(load(e, bin_), kInvalid, {"past the end of bufferView"});
}

TEST_F(Malformed, BufferViewPastItsBuffer) {
  json d = doc_;
  d["bufferViews"][0]["byteLength"] = bin_.size() + 100;
  expectError(load(d, bin_), kInvalid, {"bufferView 0", "past the end of buffer 0"});
  json e = doc_;
  e["bufferViews"][1]["byteOffset"] = bin_.size();
  expectError(load(e, bin_), kInvalid, {"bufferView 1", "past the end of buffer 0"});
  json f = doc_;
  f["buffers"][0]["byteLength"] = bin_.size() + 4;  // more than the BIN chunk holds
  expectError(load(f, bin_), kInvalid, {"buffer 0", "exceeds the GLB BIN chunk"});
}

TEST_F(Malformed, MissingBuffer) {
  json d = doc_;
  d["bufferViews"][0]["buffer"] = 3;
  expectError(load(d, bin_), kInvalid, {"bufferView 0", "missing buffer 3"});
  json e = doc_;
  e.erase("buffers");
  expectError(load(e, bin_), kInvalid, {"missing buffer 0"});
  expectError(loadGltf(makeGlb(doc_, "", false), "model.glb"), kInvalid,
              {"buffer 0", "missing buffer", "no BIN chunk"});
  json f = doc_;
  f["accessors"][0]["bufferView"] = 42;
  expectError(load(f, bin_), kInvalid, {"missing bufferView 42"});
  json g = doc_;
  g["meshes"][0]["primitives"][0]["indices"] = 17;
  expectError(load(g, bin_), kInvalid, {"accessor", "17"});
}

TEST_F(Malformed, ExternalUriRefusedUnlessBaseDir) {
  json d = doc_;
  d["buffers"][0]["uri"] = "model.bin";
  std::string const text = d.dump();
  expectError(loadGltf(text, "model.gltf"), kInvalid,
              {"model.gltf: buffer 0: external URI 'model.bin' refused"});
  json e = doc_;
  e["buffers"][0]["uri"] = "../../etc/passwd";
  GltfLoadOptions o;
  o.base_dir = "/tmp";
  expectError(loadGltf(e.dump(), "model.gltf", o), kInvalid,
              {"buffer 0: URI '../../etc/passwd' refused", "'..' segment leaves the folder"});
  json f = doc_;
  f["buffers"][0]["uri"] = "/etc/passwd";
  expectError(loadGltf(f.dump(), "model.gltf", o), kInvalid, {"'/etc/passwd' refused", "absolute path"});
  // A data: URI buffer is fine in a .gltf.
  json g = doc_;
  g["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin_);
  Result<LoadedMesh> r = loadGltf(g.dump(), "model.gltf");
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_EQ(r->mesh.numFaces(), 4);
}

TEST_F(Malformed, ExternalBufferLoadsFromBaseDir) {
  std::string const dir = ::testing::TempDir();
  {
    std::ofstream out(dir + "/sigparam_mesh_test.bin", std::ios::binary);
    out << bin_;
  }
  json d = doc_;
  d["buffers"][0]["uri"] = "sigparam_mesh_test.bin";
  GltfLoadOptions o;
  o.base_dir = dir;
  Result<LoadedMesh> r = loadGltf(d.dump(), "model.gltf", o);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_EQ(r->mesh.numFaces(), 4);
}

TEST_F(Malformed, NanAndInfPositions) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    std::string bin = bin_;
    size_t const off = binOffsetOf(accessorOf("POSITION")) + 2 * 12 + 4;  // vertex 2, y
    std::memcpy(&bin[off], &bad, 4);
    expectError(load(doc_, bin), kInvalid, {"mesh 0 primitive 0: POSITION accessor", "vertex 2", "non-finite"});
  }
}

TEST_F(Malformed, OnlyPointsAndLines) {
  json d = doc_;
  d["meshes"][0]["primitives"][0]["mode"] = 0;
  json p = d["meshes"][0]["primitives"][0];
  p["mode"] = 1;
  d["meshes"][0]["primitives"].push_back(p);
  expectError(load(d, bin_), kInvalid, {"no triangles", "2 point/line primitives ignored"});
  json e = doc_;
  e["meshes"][0]["primitives"][0]["mode"] = 9;
  expectError(load(e, bin_), kInvalid, {"'mode'"});
}

TEST_F(Malformed, WrongComponentTypes) {
  json d = doc_;
  d["accessors"][accessorOf("POSITION")]["componentType"] = 5121;
  expectError(load(d, bin_), kInvalid, {"POSITION accessor", "component type 5121"});
  json e = doc_;
  e["accessors"][accessorOf(nullptr)]["componentType"] = 5126;
  expectError(load(e, bin_), kInvalid, {"indices accessor", "component type 5126"});
  json f = doc_;
  f["accessors"][accessorOf("POSITION")]["type"] = "VEC2";
  expectError(load(f, bin_), kInvalid, {"POSITION accessor", "type VEC2"});
  json g = doc_;
  g["meshes"][0]["primitives"][0]["attributes"].erase("POSITION");
  expectError(load(g, bin_), kInvalid, {"POSITION attribute missing"});
  json h = doc_;
  h["accessors"][0]["count"] = 4294967296ll;
  expectError(load(h, bin_), kInvalid, {"accessor 0", "'count'"});
}

TEST_F(Malformed, DeepJsonNodeCyclesAndBadTransforms) {
  std::string deep = "{\"asset\":{\"version\":\"2.0\",\"extras\":";
  for (int i = 0; i < 100; ++i) deep += "[";
  for (int i = 0; i < 100; ++i) deep += "]";
  deep += "}}";
  expectError(loadGltf(deep, "deep.gltf"), kInvalid, {"nested deeper"});
  json d = doc_;
  d["nodes"] = json::array({{{"mesh", 0}, {"children", {1}}}, {{"children", {0}}}});
  expectError(load(d, bin_), kInvalid, {"reached twice"});
  json e = doc_;
  e["nodes"][0]["matrix"] = {1, 0, 0};
  expectError(load(e, bin_), kInvalid, {"node 0", "matrix has 3 numbers"});
  json f = doc_;
  f["nodes"][0]["mesh"] = 5;
  expectError(load(f, bin_), kInvalid, {"node 0: mesh 5 missing"});
}

TEST_F(Malformed, LimitsAreResourceExhausted) {
  GltfLoadOptions o;
  o.max_faces = 3;
  expectError(loadGltf(glb_, "model.glb", o), StatusCode::kResourceExhausted, {"max_faces"});
  GltfLoadOptions p;
  p.max_vertices = 3;
  expectError(loadGltf(glb_, "model.glb", p), StatusCode::kResourceExhausted, {"max_vertices"});
  // Many instances of one mesh count against the limit before any allocation.
  json d = doc_;
  d["nodes"] = json::array();
  d["scenes"][0]["nodes"] = json::array();
  for (int i = 0; i < 1000; ++i) {
    d["nodes"].push_back({{"mesh", 0}});
    d["scenes"][0]["nodes"].push_back(i);
  }
  GltfLoadOptions q;
  q.max_faces = 3000;
  expectError(load(d, bin_, q), StatusCode::kResourceExhausted, {"max_faces"});
}

// The compression and quantization extensions are read (gltf_compressed_test.cpp): requiring them
// is fine for primitives that do not use them; the newer meshopt codec is refused by name.
TEST_F(Malformed, RequiredExtensions) {
  json d = doc_;
  d["extensionsRequired"] = {"KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_mesh_quantization"};
  Result<LoadedMesh> r = load(d, bin_);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_EQ(r->mesh.numFaces(), 4);
  d["extensionsRequired"] = {"KHR_meshopt_compression"};
  expectError(load(d, bin_), kInvalid, {"unsupported extension KHR_meshopt_compression"});
}

// ------------------------------------------------------------------------------- features

// A .gltf with one data: URI buffer built from `bin`.
json gltfWith(std::string const& bin) {
  json d;
  d["asset"] = {{"version", "2.0"}};
  d["buffers"] = json::array({{{"byteLength", bin.size()},
                               {"uri", "data:application/octet-stream;base64," + base64(bin)}}});
  d["bufferViews"] = json::array();
  d["accessors"] = json::array();
  return d;
}
int addView(json& d, size_t offset, size_t length, int stride = 0) {
  json v = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", length}};
  if (stride) v["byteStride"] = stride;
  d["bufferViews"].push_back(v);
  return static_cast<int>(d["bufferViews"].size()) - 1;
}
int addAccessor(json& d, json a) {
  d["accessors"].push_back(a);
  return static_cast<int>(d["accessors"].size()) - 1;
}

// Five vertices on a zig-zag; strip and fan primitives over them.
// pos2: the same five vertices lifted to z = 1 (a second, disjoint surface).
struct StripFixture {
  std::string bin;
  json doc;
  int pos, idx, pos2;
};
StripFixture stripFixture() {
  StripFixture s;
  float const p[5][3] = {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}, {2, 0, 0}};
  for (auto const& v : p)
    for (float x : v) appendRaw(s.bin, x);
  for (uint16_t i : {0, 1, 2, 3, 4}) appendRaw(s.bin, i);
  appendRaw(s.bin, uint16_t(0));
  for (auto const& v : p) {
    appendRaw(s.bin, v[0]);
    appendRaw(s.bin, v[1]);
    appendRaw(s.bin, 1.0f);
  }
  s.doc = gltfWith(s.bin);
  int const pv = addView(s.doc, 0, 60);
  int const iv = addView(s.doc, 60, 10);
  int const pv2 = addView(s.doc, 72, 60);
  s.pos = addAccessor(s.doc, {{"bufferView", pv}, {"componentType", 5126}, {"count", 5}, {"type", "VEC3"}});
  s.idx = addAccessor(s.doc, {{"bufferView", iv}, {"componentType", 5123}, {"count", 5}, {"type", "SCALAR"}});
  s.pos2 = addAccessor(s.doc, {{"bufferView", pv2}, {"componentType", 5126}, {"count", 5}, {"type", "VEC3"}});
  return s;
}

TEST(GltfIo, StripsAndFansBecomeTheirTriangles) {
  StripFixture s = stripFixture();
  s.doc["meshes"] = json::array({{{"primitives",
                                   json::array({{{"attributes", {{"POSITION", s.pos}}}, {"indices", s.idx}, {"mode", 5}},
                                                {{"attributes", {{"POSITION", s.pos2}}}, {"mode", 6}}})}}});
  Result<LoadedMesh> r = loadGltf(s.doc.dump(), "strip.gltf");
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  Mesh const& m = r->mesh;
  ASSERT_EQ(m.numVertices(), 10);
  ASSERT_EQ(m.numFaces(), 6);
  // Strip (glTF spec): p_i = {v_i, v_{i+1+i%2}, v_{i+2-i%2}}.
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(1, 3, 2));
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(2, 3, 4));
  // Fan: p_i = {v_{i+1}, v_{i+2}, v_0}, vertices of the second primitive start at 5.
  EXPECT_EQ(m.F.row(3), Eigen::RowVector3i(6, 7, 5));
  EXPECT_EQ(m.F.row(4), Eigen::RowVector3i(7, 8, 5));
  EXPECT_EQ(m.F.row(5), Eigen::RowVector3i(8, 9, 5));
  EXPECT_EQ(m.face_primitive, (std::vector<int>{0, 0, 0, 1, 1, 1}));
  ASSERT_EQ(r->primitives.size(), 2u);
  EXPECT_EQ(r->primitives[1].mode, 6);
  // The strip's triangles all face +z (consistent winding).
  for (int f = 0; f < 3; ++f) {
    Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    EXPECT_LT((b - a).cross(c - a).z(), 0) << f;  // zig-zag starting downward: clockwise in xy
  }
}

TEST(GltfIo, StripWithRepeatedIndexDropsDegenerateTriangle) {
  StripFixture s = stripFixture();
  std::string bin = s.bin;
  uint16_t two = 1;
  std::memcpy(&bin[60 + 2 * 2], &two, 2);  // indices 0 1 1 3 4: triangles 0 and 1 degenerate
  s.doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin);
  s.doc["meshes"] = json::array(
      {{{"primitives", json::array({{{"attributes", {{"POSITION", s.pos}}}, {"indices", s.idx}, {"mode", 5}}})}}});
  Result<LoadedMesh> raw = loadGltf(s.doc.dump(), "strip.gltf");  // the reader does not repair
  ASSERT_TRUE(raw.isOk()) << raw.status().toString();
  EXPECT_EQ(raw->mesh.numFaces(), 3);
  Result<LoadedMesh> r = loadMeshBytes(s.doc.dump(), "strip.gltf");  // the loader does
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_EQ(r->mesh.numFaces(), 1);
  EXPECT_EQ(r->repair.zero_area_faces, 2);
  ASSERT_FALSE(r->warnings.empty());
  bool found = false;
  for (auto const& w : r->warnings) found |= w.find("zero-area") != std::string::npos;
  EXPECT_TRUE(found);
}

TEST(GltfIo, NormalizedColorsTexcoordsSparseAndStride) {
  std::string bin;
  // Interleaved POSITION (12 bytes) + pad to 16 stride.
  float const p[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  for (auto const& v : p) {
    for (float x : v) appendRaw(bin, x);
    appendRaw(bin, 0.0f);
  }
  size_t const color_off = bin.size();  // ubyte normalized VEC4
  for (int v = 0; v < 3; ++v)
    for (uint8_t c : {uint8_t(255), uint8_t(0), uint8_t(51 * v), uint8_t(255)}) appendRaw(bin, c);
  size_t const uv_off = bin.size();  // ushort normalized VEC2
  for (int v = 0; v < 3; ++v) {
    appendRaw(bin, uint16_t(65535));
    appendRaw(bin, uint16_t(v * 1000));
  }
  size_t const sparse_idx = bin.size();
  appendRaw(bin, uint8_t(2));
  bin.append(3, '\0');
  size_t const sparse_val = bin.size();
  for (float x : {0.0f, 2.0f, 0.0f}) appendRaw(bin, x);
  size_t const sig_off = bin.size();  // signed short normalized scalar attribute
  for (int16_t x : {int16_t(-32768), int16_t(0), int16_t(32767)}) appendRaw(bin, x);
  json d = gltfWith(bin);
  int const pv = addView(d, 0, 48, 16);
  int const cv = addView(d, color_off, 12);
  int const uv = addView(d, uv_off, 12);
  int const si = addView(d, sparse_idx, 1);
  int const sv = addView(d, sparse_val, 12);
  int const gv = addView(d, sig_off, 6);
  int const pos = addAccessor(d, {{"bufferView", pv}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"},
                                  {"sparse", {{"count", 1},
                                              {"indices", {{"bufferView", si}, {"componentType", 5121}}},
                                              {"values", {{"bufferView", sv}}}}}});
  int const col = addAccessor(d, {{"bufferView", cv}, {"componentType", 5121}, {"normalized", true}, {"count", 3}, {"type", "VEC4"}});
  int const tex = addAccessor(d, {{"bufferView", uv}, {"componentType", 5123}, {"normalized", true}, {"count", 3}, {"type", "VEC2"}});
  int const sig = addAccessor(d, {{"bufferView", gv}, {"componentType", 5122}, {"normalized", true}, {"count", 3}, {"type", "SCALAR"}});
  d["meshes"] = json::array({{{"primitives", json::array({{{"attributes", {{"POSITION", pos}, {"COLOR_0", col},
                                                                          {"TEXCOORD_0", tex}, {"_SIG", sig}, {"TEXCOORD_1", sig}}}}})}}});
  Result<LoadedMesh> r = loadGltf(d.dump(), "attrs.gltf");
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  Mesh const& m = r->mesh;
  ASSERT_EQ(m.numFaces(), 1);
  EXPECT_EQ(m.V.row(2), Eigen::RowVector3d(0, 2, 0));  // sparse override of vertex 2
  EXPECT_EQ(m.V.row(1), Eigen::RowVector3d(1, 0, 0));  // stride 16 honoured
  Eigen::MatrixXd const& c = m.attributes.at("COLOR_0");
  EXPECT_DOUBLE_EQ(c(1, 0), 1.0);
  EXPECT_DOUBLE_EQ(c(2, 2), 102.0 / 255.0);
  ASSERT_TRUE(m.hasUV());
  EXPECT_DOUBLE_EQ(m.UV(2, 1), 2000.0 / 65535.0);
  EXPECT_DOUBLE_EQ(m.attributes.at("_SIG")(0, 0), -1.0);
  EXPECT_DOUBLE_EQ(m.attributes.at("_SIG")(2, 0), 1.0);
  EXPECT_FALSE(m.hasAttribute("TEXCOORD_1"));  // a SCALAR one is not a UV set: left out, with a warning
  EXPECT_NE(std::find_if(r->warnings.begin(), r->warnings.end(),
                         [](std::string const& w) { return w.find("attribute TEXCOORD_1 ignored") != std::string::npos; }),
            r->warnings.end());
  // TANGENT is read (docs/FORMAT.md §1) and checked as NORMAL is: a scalar one is refused.
  json t = d;
  t["meshes"][0]["primitives"][0]["attributes"]["TANGENT"] = sig;
  expectError(loadGltf(t.dump(), "attrs.gltf"), kInvalid, {"TANGENT accessor", "SCALAR"});

  // TEXCOORD_0 as non-normalized bytes is invalid.
  json e = d;
  e["accessors"][tex]["normalized"] = false;
  expectError(loadGltf(e.dump(), "attrs.gltf"), kInvalid, {"TEXCOORD_0 accessor", "component type 5123"});
  // Sparse index past the count.
  std::string bad = bin;
  bad[sparse_idx] = 7;
  json f = d;
  f["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bad);
  expectError(loadGltf(f.dump(), "attrs.gltf"), kInvalid, {"sparse index 7 out of range"});
}

TEST(GltfIo, AttributeOnSomePrimitivesOnlyIsDropped) {
  StripFixture s = stripFixture();
  s.doc["meshes"] = json::array({{{"primitives",
                                   json::array({{{"attributes", {{"POSITION", s.pos}, {"_X", s.pos}}}, {"mode", 4}},
                                                {{"attributes", {{"POSITION", s.pos2}}}, {"indices", s.idx}, {"mode", 6}}})}}});
  Result<LoadedMesh> r = loadGltf(s.doc.dump(), "x.gltf");
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_FALSE(r->mesh.hasAttribute("_X"));
  bool found = false;
  for (auto const& w : r->warnings) found |= w.find("_X ignored") != std::string::npos;
  EXPECT_TRUE(found);
  EXPECT_EQ(r->mesh.numFaces(), 1 + 3);
}

TEST(GltfIo, NodeTransformsAndInstancing) {
  Result<std::string> g = writeGlb([] {
    Mesh m = tetrahedron();
    Eigen::MatrixXd n(4, 3);
    n << 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0;
    m.attributes["NORMAL"] = n;
    return m;
  }());
  ASSERT_TRUE(g.isOk());
  json doc;
  std::string bin;
  splitGlb(*g, doc, bin);
  // Node 0: parent translated by (10,0,0), child 1 rotated 90° about z and scaled 2; node 2 plain.
  double const h = std::sqrt(0.5);
  doc["nodes"] = json::array({{{"translation", {10, 0, 0}}, {"children", {1}}},
                              {{"mesh", 0}, {"rotation", {0, 0, h, h}}, {"scale", {2, 2, 2}}},
                              {{"mesh", 0}}});
  doc["scenes"][0]["nodes"] = {0, 2};
  Result<LoadedMesh> r = loadGltf(makeGlb(doc, bin), "nodes.glb");
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  Mesh const& m = r->mesh;
  ASSERT_EQ(m.numVertices(), 8);
  ASSERT_EQ(m.numFaces(), 8);
  // First instance in traversal order: node 1. Vertex 1 (1,0,0) -> rotate -> (0,1,0)*2 + (10,0,0).
  EXPECT_NEAR(m.V(1, 0), 10, 1e-12);
  EXPECT_NEAR(m.V(1, 1), 2, 1e-12);
  EXPECT_NEAR(m.V(1, 2), 0, 1e-12);
  Eigen::MatrixXd const& n = m.attributes.at("NORMAL");
  EXPECT_NEAR(n(0, 0), 0, 1e-12);
  EXPECT_NEAR(n(0, 1), 1, 1e-12);  // normal rotated, renormalized after the scale
  EXPECT_EQ(m.V.row(5), Eigen::RowVector3d(1, 0, 0));  // node 2 untransformed
  ASSERT_EQ(r->primitives.size(), 2u);
  EXPECT_EQ(r->primitives[0].node, 1);
  EXPECT_EQ(r->primitives[1].node, 2);
  EXPECT_EQ(m.face_primitive[4], 1);
  // Orientation kept: the signed volume of each instance is positive.
  for (int inst = 0; inst < 2; ++inst) {
    double vol = 0;
    for (int f = 4 * inst; f < 4 * inst + 4; ++f) {
      Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
      vol += a.dot(b.cross(c)) / 6;
    }
    EXPECT_GT(vol, 0) << inst;
  }

  // Without transforms: the mesh once, in its own coordinates.
  GltfLoadOptions o;
  o.apply_node_transforms = false;
  Result<LoadedMesh> plain = loadGltf(makeGlb(doc, bin), "nodes.glb", o);
  ASSERT_TRUE(plain.isOk());
  EXPECT_EQ(plain->mesh.numVertices(), 4);
  EXPECT_EQ(plain->mesh.V.row(1), Eigen::RowVector3d(1, 0, 0));

  // A mirror (negative determinant) flips the winding so the surface stays outward.
  doc["nodes"] = json::array({{{"mesh", 0}, {"scale", {-1, 1, 1}}}});
  doc["scenes"][0]["nodes"] = {0};
  Result<LoadedMesh> mirror = loadGltf(makeGlb(doc, bin), "mirror.glb");
  ASSERT_TRUE(mirror.isOk());
  double vol = 0;
  Mesh const& mm = mirror->mesh;
  for (int f = 0; f < 4; ++f) {
    Eigen::Vector3d a = mm.V.row(mm.F(f, 0)), b = mm.V.row(mm.F(f, 1)), c = mm.V.row(mm.F(f, 2));
    vol += a.dot(b.cross(c)) / 6;
  }
  EXPECT_GT(vol, 0);
  EXPECT_NEAR(mm.attributes.at("NORMAL")(0, 0), -1, 1e-12);

  // Meshes but no nodes or scenes: mesh coordinates.
  doc.erase("nodes");
  doc.erase("scenes");
  doc.erase("scene");
  Result<LoadedMesh> nonodes = loadGltf(makeGlb(doc, bin), "nonodes.glb");
  ASSERT_TRUE(nonodes.isOk()) << nonodes.status().toString();
  EXPECT_EQ(nonodes->mesh.numVertices(), 4);
  EXPECT_EQ(nonodes->primitives[0].node, -1);
}

}  // namespace
}  // namespace sigparam
