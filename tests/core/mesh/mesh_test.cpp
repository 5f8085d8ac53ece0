// subMesh and mergeMeshes (mesh/mesh.h): a mesh's faces taken apart and put back together.
#include "sigparam/mesh/mesh.h"

#include <gtest/gtest.h>

#include <vector>

namespace sigparam {
namespace {

// Four triangles of a fan around vertex 0, with UVs, one attribute and a primitive per face.
Mesh fan() {
  Mesh m;
  m.V.resize(6, 3);
  m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, -1, 1, 0, -1, 0, 0;
  m.UV.resize(6, 2);
  for (int v = 0; v < 6; ++v) m.UV.row(v) << 0.1 * v, 0.2 * v;
  m.attributes["_A"] = Eigen::MatrixXd::Zero(6, 2);
  for (int v = 0; v < 6; ++v) m.attributes["_A"].row(v) << v, -v;
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5;
  m.face_primitive = {0, 1, 0, 1};
  return m;
}

TEST(Mesh, ASubMeshKeepsItsFacesCornersAndAttributes) {
  Mesh const m = fan();
  std::vector<int> old;
  Mesh const part = subMesh(m, {3, 1}, &old);
  ASSERT_EQ(part.numFaces(), 2);
  EXPECT_EQ(part.numVertices(), 5);  // 0, 4, 5 and 2, 3
  EXPECT_EQ(old, (std::vector<int>{0, 4, 5, 2, 3}));
  for (int i = 0; i < 2; ++i)
    for (int k = 0; k < 3; ++k) {
      int const f = i == 0 ? 3 : 1;
      int const v = part.F(i, k), w = m.F(f, k);
      EXPECT_EQ(old[size_t(v)], w);
      EXPECT_EQ(part.V.row(v), m.V.row(w));
      EXPECT_EQ(part.UV.row(v), m.UV.row(w));
      EXPECT_EQ(part.attributes.at("_A").row(v), m.attributes.at("_A").row(w));
    }
  EXPECT_EQ(part.face_primitive, (std::vector<int>{1, 1}));
}

TEST(Mesh, MergingThePartsGivesEveryFaceBackInItsPlace) {
  Mesh const m = fan();
  std::vector<std::vector<int>> const faces = {{0, 2}, {3, 1}};
  std::vector<Mesh> parts;
  for (auto const& f : faces) parts.push_back(subMesh(m, f));
  Result<Mesh> merged = mergeMeshes(parts, faces, m.numFaces());
  ASSERT_TRUE(merged.isOk()) << merged.status().toString();
  EXPECT_EQ(merged->numVertices(), parts[0].numVertices() + parts[1].numVertices());
  for (int f = 0; f < m.numFaces(); ++f)
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(merged->V.row(merged->F(f, k)), m.V.row(m.F(f, k)));
      EXPECT_EQ(merged->UV.row(merged->F(f, k)), m.UV.row(m.F(f, k)));
      EXPECT_EQ(merged->attributes.at("_A").row(merged->F(f, k)), m.attributes.at("_A").row(m.F(f, k)));
    }
  EXPECT_EQ(merged->face_primitive, m.face_primitive);
  // A face given twice, a face in no part, parts of other attributes: refused.
  EXPECT_FALSE(mergeMeshes(parts, {{0, 2}, {3, 0}}, 4).isOk());
  EXPECT_FALSE(mergeMeshes({parts[0]}, {{0, 2}}, 4).isOk());
  std::vector<Mesh> other = parts;
  other[1].attributes.erase("_A");
  EXPECT_FALSE(mergeMeshes(other, faces, 4).isOk());
}

}  // namespace
}  // namespace sigparam
