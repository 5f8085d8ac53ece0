#include "sigparam/mesh/normals.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <cmath>

#include "core/signal/test_glb.h"
#include "sigparam/mesh/topology.h"

namespace sigparam {
namespace {

// Two right triangles sharing the edge o–a: face 0 (o, a, b) in the plane z = 0 (normal +z, area 1/2),
// face 1 (o, c, a) in the plane y = 0 with c = (0,0,2) (normal +y, area 1).
Mesh tent() {
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0,  // o
      1, 0, 0,     // a
      0, 1, 0,     // b
      0, 0, 2;     // c
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 3, 1;
  return m;
}

TEST(Normals, AreaWeightedHandMade) {
  MatrixX3d const n = areaWeightedVertexNormals(tent());
  Eigen::Vector3d const shared = Eigen::Vector3d(0, 2, 1).normalized();  // (0,0,1)·1 + (0,1,0)·2
  EXPECT_LT((n.row(0).transpose() - shared).norm(), 1e-15);
  EXPECT_LT((n.row(1).transpose() - shared).norm(), 1e-15);
  EXPECT_LT((n.row(2).transpose() - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);
  EXPECT_LT((n.row(3).transpose() - Eigen::Vector3d(0, 1, 0)).norm(), 1e-15);
}

TEST(Normals, AngleWeightedHandMade) {
  MatrixX3d const n = angleWeightedVertexNormals(tent());
  // At o both corners are right angles: (0,1,0)·π/2 + (0,0,1)·π/2.
  EXPECT_LT((n.row(0).transpose() - Eigen::Vector3d(0, 1, 1).normalized()).norm(), 1e-15);
  // At a: face 0's corner is 45°, face 1's corner is atan(2) (between (−1,0,0) and (−1,0,2)).
  Eigen::Vector3d const at_a = Eigen::Vector3d(0, std::atan(2.0), M_PI / 4).normalized();
  EXPECT_LT((n.row(1).transpose() - at_a).norm(), 1e-14);
  EXPECT_LT((n.row(2).transpose() - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);
  EXPECT_LT((n.row(3).transpose() - Eigen::Vector3d(0, 1, 0)).norm(), 1e-15);
  // The two rules really differ at a.
  MatrixX3d const area = areaWeightedVertexNormals(tent());
  EXPECT_GT((n.row(1) - area.row(1)).norm(), 0.1);
}

TEST(Normals, SeamCopiesGetTheWeldedNormal) {
  // Split vertex o and a into two copies each (a UV seam along o–a): face 1 uses the copies.
  Mesh m = tent();
  m.V.conservativeResize(6, 3);
  m.V.row(4) = m.V.row(0);
  m.V.row(5) = m.V.row(1);
  m.V(4, 0) = -0.0;  // -0.0 is the same position as +0.0
  m.F.row(1) << 4, 3, 5;
  for (auto fn : {&areaWeightedVertexNormals, &angleWeightedVertexNormals}) {
    MatrixX3d const welded = fn(tent(), {});
    MatrixX3d const n = fn(m, {});
    EXPECT_EQ(n.row(0), n.row(4));
    EXPECT_EQ(n.row(1), n.row(5));
    EXPECT_LT((n.row(0) - welded.row(0)).norm(), 1e-15);
    EXPECT_LT((n.row(1) - welded.row(1)).norm(), 1e-15);
  }
}

TEST(Normals, ZeroWhereTheSumIsZero) {
  Mesh m;
  m.V.resize(6, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0,  // a regular face
      2, 2, 2, 3, 3, 3, 4, 4, 4;      // a degenerate (collinear) face
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 3, 4, 5;
  // Plus an unused vertex.
  m.V.conservativeResize(7, 3);
  m.V.row(6) << 9, 9, 9;
  for (auto fn : {&areaWeightedVertexNormals, &angleWeightedVertexNormals}) {
    MatrixX3d const n = fn(m, {});
    EXPECT_LT((n.row(0).transpose() - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);
    for (int v = 3; v < 7; ++v) EXPECT_EQ(n.row(v).norm(), 0.0) << v;
  }
  // Two opposite faces on the same three positions cancel.
  Mesh two;
  two.V = m.V.topRows(3);
  two.F.resize(2, 3);
  two.F << 0, 1, 2, 0, 2, 1;
  EXPECT_EQ(areaWeightedVertexNormals(two).norm(), 0.0);
}

TEST(Normals, AngleWeightedMatchesTheBundledNormals) {
  // docs/FORMAT.md §5: the NORMAL of the data files is the angle-weighted rule (stored as float32).
  Mesh m;
  std::string err;
  ASSERT_TRUE(test::loadTestGlb(test::testDataPath("lion-head-high.glb"), &m, &err)) << err;
  ASSERT_TRUE(m.hasAttribute("NORMAL"));
  MatrixX3d const n = angleWeightedVertexNormals(m);
  Eigen::MatrixXd const& file = m.attributes.at("NORMAL");
  double max_err = 0;
  for (int v = 0; v < m.numVertices(); ++v) max_err = std::max(max_err, (n.row(v) - file.row(v)).norm());
  EXPECT_LT(max_err, 1e-5);
  // The area-weighted rule is measurably different on the same mesh.
  MatrixX3d const a = areaWeightedVertexNormals(m);
  double max_diff = 0;
  for (int v = 0; v < m.numVertices(); ++v) max_diff = std::max(max_diff, (a.row(v) - file.row(v)).norm());
  EXPECT_GT(max_diff, 1e-3);
}

}  // namespace
}  // namespace sigparam
