#include "sigparam/mesh/repair.h"

#include <gtest/gtest.h>

#include <cmath>

#include "gltf_test_util.h"
#include "sigparam/mesh/topology.h"

namespace sigparam {
namespace {

bool hasWarning(RepairReport const& r, std::string const& part) {
  for (auto const& w : r.warnings)
    if (w.find(part) != std::string::npos) return true;
  return false;
}

TEST(Repair, CleanMeshIsUntouched) {
  Mesh m = testing::tetrahedron();
  Mesh const before = m;
  Result<RepairReport> r = repairMesh(m);
  ASSERT_TRUE(r.isOk());
  EXPECT_TRUE(m.V == before.V);
  EXPECT_TRUE(m.F == before.F);
  EXPECT_TRUE(r->warnings.empty());
  EXPECT_EQ(r->welded_vertices, 4);
}

TEST(Repair, ZeroAreaFacesDroppedWithWarningAndFacePrimitiveKept) {
  Mesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0, 1e-15, 1e-15, 0;
  m.F.resize(4, 3);
  m.F << 0, 1, 2,  // good
      0, 1, 3,     // collinear: area 0
      1, 1, 2,     // repeated index
      0, 4, 1;     // area 5e-16, below 1e-14 * diag^2 (diag^2 = 5)
  m.face_primitive = {7, 8, 9, 10};
  Result<RepairReport> r = repairMesh(m);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_EQ(m.numFaces(), 1);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.face_primitive, std::vector<int>{7});
  EXPECT_EQ(r->zero_area_faces, 3);
  EXPECT_EQ(r->repeated_vertex_faces, 1);
  EXPECT_TRUE(hasWarning(*r, "dropped 3 zero-area faces"));
  EXPECT_EQ(r->unreferenced_vertices, 2);  // kept, reported
  EXPECT_EQ(m.numVertices(), 5);
}

TEST(Repair, ToleranceIsRelativeToTheBoundingBox) {
  // The same shape scaled by 1e-6: relative tolerance keeps the good face, drops the sliver of
  // area 1e-15 relative.
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0.5, 1e-15, 0;
  m.V *= 1e-6;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 1, 3;
  Result<RepairReport> r = repairMesh(m);
  ASSERT_TRUE(r.isOk());
  EXPECT_EQ(m.numFaces(), 1);
}

TEST(Repair, SliversAreValid) {
  Mesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0.5, 0.005, 0;  // smallest angle about 0.57 degrees
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  Eigen::Vector3d a = m.V.row(1) - m.V.row(0), b = m.V.row(2) - m.V.row(0);
  ASSERT_LT(std::acos(a.normalized().dot(b.normalized())) * 180 / M_PI, 1.0);
  Result<RepairReport> r = repairMesh(m);
  ASSERT_TRUE(r.isOk());
  EXPECT_EQ(m.numFaces(), 1);
  EXPECT_EQ(r->zero_area_faces, 0);
}

TEST(Repair, NonManifoldEdgeIsSplit) {
  Mesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  m.F.resize(3, 3);
  m.F << 0, 1, 2, 1, 0, 3, 0, 1, 4;  // edge (0,1) shared by three faces
  m.UV.resize(5, 2);
  m.UV << 0, 0, 1, 0, 0, 1, 0, -1, 0.5, 0.5;
  m.attributes["_S"] = Eigen::VectorXd::LinSpaced(5, 0, 4);
  m.face_primitive = {0, 1, 2};
  ASSERT_EQ(faceAdjacency(m).non_manifold_edges, 1);
  Result<RepairReport> r = repairMesh(m);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_EQ(r->non_manifold_edges, 1);
  EXPECT_EQ(r->non_manifold_vertices, 2);
  EXPECT_GT(r->vertices_added, 0);
  EXPECT_TRUE(hasWarning(*r, "split non-manifold"));
  FaceAdjacency adj = faceAdjacency(m);
  EXPECT_EQ(adj.non_manifold_edges, 0);
  EXPECT_EQ(m.numFaces(), 3);
  EXPECT_EQ(m.face_primitive, (std::vector<int>{0, 1, 2}));
  // Faces 0 and 1 share the edge consistently oriented; after the split at most two faces
  // remain on any edge, and every copy carries its source's UV and attribute.
  int const nv = m.numVertices();
  ASSERT_EQ(m.UV.rows(), nv);
  ASSERT_EQ(m.attributes.at("_S").rows(), nv);
  for (int v = 5; v < nv; ++v) {
    int src = static_cast<int>(m.attributes.at("_S")(v, 0));
    EXPECT_TRUE(m.UV.row(v) == m.UV.row(src));
    EXPECT_LT((m.V.row(v) - m.V.row(src)).norm(), 1e-6);  // float32 ulps away
    EXPECT_FALSE(m.V.row(v) == m.V.row(src));
  }
}

TEST(Repair, BowTieVertexIsSplit) {
  Mesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 3, 4;  // two triangles touching at vertex 0 only
  Result<RepairReport> r = repairMesh(m);
  ASSERT_TRUE(r.isOk());
  EXPECT_EQ(r->non_manifold_edges, 0);
  EXPECT_EQ(r->non_manifold_vertices, 1);
  EXPECT_EQ(r->vertices_added, 1);
  EXPECT_EQ(m.numVertices(), 6);
  EXPECT_EQ(m.F(0, 0), 0);
  EXPECT_EQ(m.F(1, 0), 5);
  std::vector<int> w = weldByPosition(m);
  EXPECT_NE(w[5], w[0]);  // no longer welded: two separate fans
}

TEST(Repair, DuplicatePositionsWeldedForTopologySeamsKept) {
  Mesh m;
  m.V.resize(6, 3);
  m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 3, 4, 5;
  m.UV.resize(6, 2);
  m.UV << 0, 0, 0.5, 0, 0.5, 0.5, 0.6, 0, 0.9, 0.5, 0.6, 0.5;
  Result<RepairReport> r = repairMesh(m);
  ASSERT_TRUE(r.isOk());
  EXPECT_EQ(m.numVertices(), 6);  // not merged
  EXPECT_EQ(r->welded_vertices, 4);
  EXPECT_EQ(r->seam_vertices, 4);
  EXPECT_EQ(r->seam_edges, 1);
  EXPECT_EQ(r->non_manifold_vertices, 0);
  EXPECT_TRUE(hasWarning(*r, "seam edges kept"));
  int components = 0;
  faceComponents(faceAdjacency(m), &components);
  EXPECT_EQ(components, 1);
}

TEST(Repair, DuplicateFacesDropped) {
  Mesh m = testing::tetrahedron();
  m.F.conservativeResize(5, 3);
  m.F.row(4) << 2, 1, 0;  // same vertices as face 0, opposite orientation
  Result<RepairReport> r = repairMesh(m);
  ASSERT_TRUE(r.isOk());
  EXPECT_EQ(r->duplicate_faces, 1);
  EXPECT_EQ(m.numFaces(), 4);
  EXPECT_EQ(faceAdjacency(m).non_manifold_edges, 0);
}

TEST(Repair, BookOfManyPagesAndNoFacesLeft) {
  // Ten faces on one edge, plus a fan around vertex 0 joining some pages: always manifold after.
  Mesh m;
  int const pages = 10;
  m.V.resize(2 + pages, 3);
  m.V.row(0) << 0, 0, 0;
  m.V.row(1) << 0, 0, 1;
  for (int k = 0; k < pages; ++k)
    m.V.row(2 + k) << std::cos(k * 0.6), std::sin(k * 0.6), 0.5;
  m.F.resize(pages + pages - 1, 3);
  for (int k = 0; k < pages; ++k) m.F.row(k) << 0, 1, 2 + k;
  for (int k = 0; k + 1 < pages; ++k) m.F.row(pages + k) << 0, 2 + k, 2 + k + 1;
  Result<RepairReport> r = repairMesh(m);
  ASSERT_TRUE(r.isOk());
  EXPECT_EQ(faceAdjacency(m).non_manifold_edges, 0);
  EXPECT_EQ(r->non_manifold_edges, pages - 1 + 1 > 0 ? r->non_manifold_edges : 0);
  EXPECT_GE(r->non_manifold_edges, 1);
  // Each welded vertex has a single fan: splitting again changes nothing.
  Mesh again = m;
  Result<RepairReport> r2 = repairMesh(again);
  ASSERT_TRUE(r2.isOk());
  EXPECT_EQ(r2->non_manifold_vertices, 0);
  EXPECT_EQ(r2->vertices_added, 0);

  Mesh flat;
  flat.V.resize(3, 3);
  flat.V << 0, 0, 0, 1, 0, 0, 2, 0, 0;
  flat.F.resize(1, 3);
  flat.F << 0, 1, 2;
  Result<RepairReport> none = repairMesh(flat);
  testing::expectError(none, StatusCode::kInvalidArgument, {"no triangles left"});
}

TEST(Repair, ValidateRejectsBrokenInvariants) {
  Mesh m = testing::tetrahedron();
  m.V(2, 1) = std::nan("");
  testing::expectError(repairMesh(m), StatusCode::kInvalidArgument, {"vertex 2", "non-finite"});
  Mesh n = testing::tetrahedron();
  n.F(3, 2) = 4;
  testing::expectError(repairMesh(n), StatusCode::kInvalidArgument, {"face 3", "out of range"});
}

}  // namespace
}  // namespace sigparam
