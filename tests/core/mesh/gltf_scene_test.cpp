// The node hierarchy of a glTF input: recorded by loadGltf (LoadedMesh::scene) and written back by
// writeGlbWithScene (docs/FORMAT.md §1: a result keeps the input's node hierarchy).
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "gltf_test_util.h"
#include "sigparam/mesh/gltf_io.h"
#include "sigparam/mesh/tangents.h"

namespace sigparam {
namespace {

using testing::hierarchyGlb;
using testing::json;
using testing::makeGlb;
using testing::splitGlb;

json docOf(std::string const& glb) {
  json doc;
  std::string bin;
  splitGlb(glb, doc, bin);
  return doc;
}

LoadedMesh load(std::string const& glb, GltfLoadOptions const& o = {}) {
  Result<LoadedMesh> r = loadGltf(glb, "hierarchy.glb", o);
  EXPECT_TRUE(r.isOk()) << r.status().toString();
  return r.isOk() ? std::move(r).value() : LoadedMesh{};
}

// UVs in [0,1]² that differ between vertices (the values an atlas would give).
void giveUv(Mesh& m) {
  m.UV.resize(m.numVertices(), 2);
  for (int v = 0; v < m.numVertices(); ++v) m.UV.row(v) << (v % 17) / 16.0, (v % 13) / 12.0;
}

std::vector<int> facesPerPrimitive(LoadedMesh const& m) {
  std::vector<int> n(m.primitives.size(), 0);
  for (int p : m.mesh.face_primitive) ++n[size_t(p)];
  return n;
}

// The two meshes have the same faces in the same order, corner by corner: world positions and
// NORMAL within tol, UV within float32 rounding.
void expectSameSurface(Mesh const& a, Mesh const& b, double tol) {
  ASSERT_EQ(a.numFaces(), b.numFaces());
  ASSERT_TRUE(b.hasUV());
  double pos = 0, nrm = 0, uv = 0;
  for (int f = 0; f < a.numFaces(); ++f)
    for (int k = 0; k < 3; ++k) {
      int const va = a.F(f, k), vb = b.F(f, k);
      pos = std::max(pos, (a.V.row(va) - b.V.row(vb)).cwiseAbs().maxCoeff());
      nrm = std::max(nrm, (a.attributes.at("NORMAL").row(va) - b.attributes.at("NORMAL").row(vb))
                              .cwiseAbs()
                              .maxCoeff());
      uv = std::max(uv, (a.UV.row(va) - b.UV.row(vb)).cwiseAbs().maxCoeff());
    }
  EXPECT_LE(pos, tol);
  EXPECT_LE(nrm, tol);
  EXPECT_LE(uv, 1e-7);
}

TEST(GltfScene, LoaderRecordsTheHierarchy) {
  LoadedMesh const in = load(hierarchyGlb());
  GltfSceneInfo const& s = in.scene;
  ASSERT_EQ(s.nodes.size(), 5u);
  std::vector<std::string> names;
  for (auto const& n : s.nodes) names.push_back(n.name);
  EXPECT_EQ(names, (std::vector<std::string>{"Rig", "Body", "Arm", "Twin", "Marker"}));
  EXPECT_EQ(s.nodes[0].children, (std::vector<int>{1, 2}));
  EXPECT_EQ(s.nodes[3].children, (std::vector<int>{4}));
  EXPECT_TRUE(s.nodes[1].children.empty());
  EXPECT_EQ(s.nodes[0].translation, (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(s.nodes[0].scale, (std::vector<double>{2, 0.5, 1.5}));
  EXPECT_EQ(s.nodes[0].rotation.size(), 4u);
  EXPECT_TRUE(s.nodes[0].matrix.empty());
  EXPECT_EQ(s.nodes[1].matrix,
            (std::vector<double>{1.5, 0, 0, 0, 0, 0, 1.5, 0, 0, -1.5, 0, 0, 0, 1, 0, 1}));
  EXPECT_TRUE(s.nodes[1].translation.empty());
  EXPECT_EQ(s.nodes[1].mesh, 0);
  EXPECT_EQ(s.nodes[3].mesh, 1);
  EXPECT_EQ(s.nodes[4].mesh, -1);
  EXPECT_EQ(json::parse(s.nodes[0].extras_json), json({{"role", "root"}, {"id", 7}}));
  EXPECT_EQ(s.nodes[2].extras_json, "");
  ASSERT_EQ(s.scenes.size(), 2u);
  EXPECT_EQ(s.scenes[0].name, "Main");
  EXPECT_EQ(s.scenes[0].nodes, (std::vector<int>{0, 3}));
  EXPECT_EQ(s.scenes[1].name, "Alt");
  EXPECT_EQ(s.default_scene, 0);
  ASSERT_EQ(s.meshes.size(), 2u);
  EXPECT_EQ(s.meshes[0].name, "Pair");
  EXPECT_EQ(json::parse(s.meshes[0].extras_json), json({{"kind", "pair"}}));
  EXPECT_EQ(s.meshes[1].name, "Blob");
  // Mesh 0 once (node 1, two primitives), mesh 1 twice (nodes 2 and 3).
  ASSERT_EQ(in.primitives.size(), 4u);
  EXPECT_EQ(in.primitives[0].node, 1);
  EXPECT_EQ(in.primitives[1].node, 1);
  EXPECT_EQ(in.primitives[2].node, 2);
  EXPECT_EQ(in.primitives[3].node, 3);

  // Without node transforms there is no hierarchy to write back.
  GltfLoadOptions o;
  o.apply_node_transforms = false;
  EXPECT_TRUE(load(hierarchyGlb(), o).scene.empty());
}

TEST(GltfScene, WriteKeepsNodesTransformsMeshesAndWorldGeometry) {
  std::string const input = hierarchyGlb();
  LoadedMesh in = load(input);
  giveUv(in.mesh);
  GltfWriteOptions wo;
  wo.material = GltfWriteOptions::Material::kBaseColor;
  std::string why = "unset";
  Result<std::string> glb = writeGlbWithScene(in.mesh, in, wo, &why);
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  EXPECT_EQ(why, "");

  json const src = docOf(input), out = docOf(*glb);
  // Nodes: same order, names, transforms (the same numbers), children, extras.
  ASSERT_EQ(out["nodes"].size(), src["nodes"].size());
  for (size_t i = 0; i < src["nodes"].size(); ++i)
    for (char const* key :
         {"name", "matrix", "translation", "rotation", "scale", "children", "extras"})
      EXPECT_EQ(out["nodes"][i].value(key, json()), src["nodes"][i].value(key, json()))
          << "node " << i << " " << key;
  EXPECT_EQ(out["scenes"], src["scenes"]);
  EXPECT_EQ(out["scene"], 0);
  // One output mesh per instancing node; the second instance of "Blob" renamed.
  auto meshOf = [&](int node) -> json const& {
    return out["meshes"][out["nodes"][size_t(node)]["mesh"].get<size_t>()];
  };
  EXPECT_FALSE(out["nodes"][0].contains("mesh"));
  EXPECT_FALSE(out["nodes"][4].contains("mesh"));
  ASSERT_EQ(out["meshes"].size(), 3u);
  EXPECT_EQ(meshOf(1)["name"], "Pair");
  EXPECT_EQ(meshOf(1)["extras"], json({{"kind", "pair"}}));
  EXPECT_EQ(meshOf(1)["primitives"].size(), 2u);
  EXPECT_EQ(meshOf(2)["name"], "Blob");
  EXPECT_EQ(meshOf(3)["name"], "Blob.1");
  EXPECT_FALSE(meshOf(3).contains("extras"));
  for (auto const& m : out["meshes"])
    for (auto const& p : m["primitives"]) {
      EXPECT_EQ(p["material"], 0);
      EXPECT_TRUE(p["attributes"].contains("TEXCOORD_0"));
      EXPECT_TRUE(p["attributes"].contains("NORMAL"));
    }

  // Read back in world coordinates: the same surface, the same primitive instances.
  LoadedMesh const back = load(*glb);
  expectSameSurface(in.mesh, back.mesh, 1e-5);
  EXPECT_EQ(facesPerPrimitive(back), facesPerPrimitive(in));
  ASSERT_EQ(back.primitives.size(), in.primitives.size());
  for (size_t p = 0; p < in.primitives.size(); ++p) {
    EXPECT_EQ(back.primitives[p].node, in.primitives[p].node) << p;
    EXPECT_TRUE(back.primitives[p].world.isApprox(in.primitives[p].world, 1e-12)) << p;
  }
  ASSERT_EQ(back.scene.nodes.size(), 5u);
  EXPECT_EQ(back.scene.nodes[3].name, "Twin");

  // Every POSITION accessor's min/max is that of its own (node-frame) positions.
  GltfLoadOptions raw;
  raw.apply_node_transforms = false;
  LoadedMesh const local = load(*glb, raw);
  std::vector<Eigen::Vector3d> mn(local.primitives.size(), Eigen::Vector3d::Constant(1e300));
  std::vector<Eigen::Vector3d> mx(local.primitives.size(), Eigen::Vector3d::Constant(-1e300));
  for (int f = 0; f < local.mesh.numFaces(); ++f)
    for (int k = 0; k < 3; ++k) {
      size_t const p = size_t(local.mesh.face_primitive[size_t(f)]);
      Eigen::Vector3d const x = local.mesh.V.row(local.mesh.F(f, k)).transpose();
      mn[p] = mn[p].cwiseMin(x);
      mx[p] = mx[p].cwiseMax(x);
    }
  for (size_t p = 0; p < local.primitives.size(); ++p) {
    auto const& prim = out["meshes"][size_t(local.primitives[p].mesh)]["primitives"]
                          [size_t(local.primitives[p].primitive)];
    auto const& acc = out["accessors"][prim["attributes"]["POSITION"].get<size_t>()];
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(acc["min"][size_t(k)].get<double>(), mn[p][k]) << p;
      EXPECT_EQ(acc["max"][size_t(k)].get<double>(), mx[p][k]) << p;
    }
  }
  // Node frames, not world: the Blob primitive is stored once per instance with the same local
  // positions (its two instances differ only by their node transforms).
  EXPECT_EQ(
      out["accessors"][meshOf(2)["primitives"][0]["attributes"]["POSITION"].get<size_t>()]["min"],
      out["accessors"][meshOf(3)["primitives"][0]["attributes"]["POSITION"].get<size_t>()]["min"]);
}

// NORMAL and TANGENT written into node frames (by the transpose and the inverse of each node's
// linear part, docs/FORMAT.md §7.1) read back in world space as they were, through rotations,
// a non-uniform scale and a mirror; TANGENT stays unit, orthogonal to NORMAL, w kept.
TEST(GltfScene, TangentFramesSurviveTheNodeTransforms) {
  LoadedMesh in = load(hierarchyGlb());
  giveUv(in.mesh);
  Result<Mesh> framed = withTangentFrames(in.mesh);
  ASSERT_TRUE(framed.isOk()) << framed.status().toString();
  Result<std::string> glb = writeGlbWithScene(*framed, in, {});
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  auto const doc = docOf(*glb);  // kept: a range over a temporary's member would dangle
  for (auto const& m : doc["meshes"])
    for (auto const& p : m["primitives"]) EXPECT_TRUE(p["attributes"].contains("TANGENT"));
  LoadedMesh const back = load(*glb);
  ASSERT_EQ(back.mesh.numFaces(), framed->numFaces());
  ASSERT_TRUE(back.mesh.hasAttribute("TANGENT"));
  Eigen::MatrixXd const& t0 = framed->attributes.at("TANGENT");
  Eigen::MatrixXd const& t1 = back.mesh.attributes.at("TANGENT");
  Eigen::MatrixXd const& n1 = back.mesh.attributes.at("NORMAL");
  double worst = 0;
  for (int f = 0; f < framed->numFaces(); ++f)
    for (int k = 0; k < 3; ++k) {
      int const a = framed->F(f, k), b = back.mesh.F(f, k);
      worst = std::max(worst, (t0.row(a).head<3>() - t1.row(b).head<3>()).norm());
      EXPECT_EQ(t0(a, 3), t1(b, 3));
      EXPECT_NEAR(t1.row(b).head<3>().norm(), 1, 1e-6);
      EXPECT_NEAR(t1.row(b).head<3>().dot(n1.row(b)), 0, 1e-5);
    }
  EXPECT_LT(worst, 1e-5);
}

TEST(GltfScene, VertexUsedByTwoPrimitivesIsDuplicated) {
  LoadedMesh in = load(hierarchyGlb());
  Mesh& m = in.mesh;
  giveUv(m);
  // Let a face of primitive 1 (the grid of "Body") use a vertex of primitive 0 (its sphere).
  int f0 = -1, f1 = -1;
  for (int f = 0; f < m.numFaces(); ++f) {
    if (m.face_primitive[size_t(f)] == 0 && f0 < 0) f0 = f;
    if (m.face_primitive[size_t(f)] == 1 && f1 < 0) f1 = f;
  }
  ASSERT_GE(f0, 0);
  ASSERT_GE(f1, 0);
  m.F(f1, 0) = m.F(f0, 0);
  std::vector<std::set<int>> used(in.primitives.size());
  std::set<int> all;
  for (int f = 0; f < m.numFaces(); ++f)
    for (int k = 0; k < 3; ++k) {
      used[size_t(m.face_primitive[size_t(f)])].insert(m.F(f, k));
      all.insert(m.F(f, k));
    }
  Result<std::string> glb = writeGlbWithScene(m, in);
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  json const out = docOf(*glb);
  auto const& body = out["meshes"][out["nodes"][1]["mesh"].get<size_t>()]["primitives"];
  size_t total = 0;
  for (size_t p = 0; p < 2; ++p) {
    size_t const count =
        out["accessors"][body[p]["attributes"]["POSITION"].get<size_t>()]["count"].get<size_t>();
    EXPECT_EQ(count, used[p].size()) << p;
    total += count;
  }
  EXPECT_EQ(total, used[0].size() + used[1].size());
  EXPECT_GT(used[0].size() + used[1].size() + used[2].size() + used[3].size(), all.size());
  // Each primitive self-contained (the loader checks every index against its own accessors) and
  // the surface unchanged.
  LoadedMesh const back = load(*glb);
  expectSameSurface(m, back.mesh, 1e-5);
}

TEST(GltfScene, FallsBackToOneNodeWithoutAUsableHierarchy) {
  auto expectOneNode = [](Result<std::string> const& glb) {
    ASSERT_TRUE(glb.isOk()) << glb.status().toString();
    json const out = docOf(*glb);
    EXPECT_EQ(out["nodes"], json::parse(R"([{"mesh":0}])"));
    EXPECT_EQ(out["meshes"].size(), 1u);
    EXPECT_EQ(out["meshes"][0]["primitives"].size(), 1u);
  };
  std::string why;
  // Loaded without node transforms: nothing to write back.
  GltfLoadOptions o;
  o.apply_node_transforms = false;
  LoadedMesh plain = load(hierarchyGlb(), o);
  expectOneNode(writeGlbWithScene(plain.mesh, plain, {}, &why));
  EXPECT_NE(why.find("no node hierarchy"), std::string::npos) << why;

  LoadedMesh const in = load(hierarchyGlb());
  // A singular world matrix cannot bring positions back into the node's frame.
  LoadedMesh singular = in;
  singular.primitives[2].world.block<3, 1>(0, 0).setZero();
  expectOneNode(writeGlbWithScene(in.mesh, singular, {}, &why));
  EXPECT_NE(why.find("node 2: singular"), std::string::npos) << why;
  // face_primitive that does not name a primitive instance of the source.
  Mesh stray = in.mesh;
  stray.face_primitive[3] = 99;
  expectOneNode(writeGlbWithScene(stray, in, {}, &why));
  EXPECT_NE(why.find("face 3"), std::string::npos) << why;
  // Extras that are not JSON (GltfSceneInfo is public: a caller can fill it) are not dropped
  // silently: the hierarchy is not written and the reason says why.
  LoadedMesh bad_extras = in;
  bad_extras.scene.nodes[1].extras_json = "{not json";
  expectOneNode(writeGlbWithScene(in.mesh, bad_extras, {}, &why));
  EXPECT_NE(why.find("node 1: extras are not JSON"), std::string::npos) << why;
  // Errors of the mesh itself are errors, as for writeGlb.
  Mesh bad = in.mesh;
  bad.F(0, 0) = bad.numVertices();
  EXPECT_FALSE(writeGlbWithScene(bad, in).isOk());
  GltfWriteOptions needs_uv;
  needs_uv.material = GltfWriteOptions::Material::kBaseColor;
  EXPECT_FALSE(writeGlbWithScene(in.mesh, in, needs_uv).isOk());
}

TEST(GltfScene, HierarchyThatCannotBeWrittenIsDroppedWithAWarning) {
  json doc;
  std::string bin;
  splitGlb(hierarchyGlb(), doc, bin);
  // Nodes outside the default scene, node 6 a child of both 5 and 0: not valid glTF to write.
  doc["nodes"].push_back({{"name", "Stray"}, {"children", {6}}});
  doc["nodes"].push_back({{"name", "Shared"}});
  doc["nodes"][0]["children"].push_back(6);
  doc["scenes"][1]["nodes"] = {5};
  LoadedMesh const in = load(makeGlb(doc, bin));
  EXPECT_TRUE(in.scene.empty());
  bool warned = false;
  for (auto const& w : in.warnings) warned |= w.find("node 6 has two parents") != std::string::npos;
  EXPECT_TRUE(warned);
  // A cycle outside the default scene.
  splitGlb(hierarchyGlb(), doc, bin);
  doc["nodes"].push_back({{"name", "A"}, {"children", {6}}});
  doc["nodes"].push_back({{"name", "B"}, {"children", {5}}});
  LoadedMesh const cyc = load(makeGlb(doc, bin));
  EXPECT_TRUE(cyc.scene.empty());
  // The surface is loaded all the same.
  EXPECT_EQ(cyc.mesh.numFaces(), load(hierarchyGlb()).mesh.numFaces());
  // A scene listing a child node as a root, or a root twice (glTF requires unique roots).
  for (int variant = 0; variant < 2; ++variant) {
    splitGlb(hierarchyGlb(), doc, bin);
    int const child = doc["nodes"][0]["children"][0].get<int>();
    if (variant == 0) doc["scenes"][1]["nodes"].push_back(child);
    else doc["scenes"][1]["nodes"].push_back(doc["scenes"][1]["nodes"][0]);
    LoadedMesh const bad = load(makeGlb(doc, bin));
    EXPECT_TRUE(bad.scene.empty()) << variant;
    bool said = false;
    for (auto const& w : bad.warnings) {
      said |= w.find(variant == 0 ? "is not a root" : "listed twice") != std::string::npos;
    }
    EXPECT_TRUE(said) << variant;
  }
}

}  // namespace
}  // namespace sigparam
