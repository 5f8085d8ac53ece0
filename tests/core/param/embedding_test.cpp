// Disk topology checks, the mean-value (Tutte) embedding, the embedding check and the inversion bound.
#include "sigparam/param/embedding.h"

#include <gtest/gtest.h>

#include "core/param/param_test_support.h"
#include "sigparam/param/injective_descent.h"

namespace sigparam {
namespace {

using param_test::dataPath;
using param_test::fillHoles;
using param_test::loadGlb;

class BundledDisk : public ::testing::TestWithParam<char const*> {};

TEST_P(BundledDisk, TutteEmbeddingIsBijective) {
  param_test::SimpleMesh m = fillHoles(loadGlb(dataPath(GetParam())));
  ASSERT_GT(m.F.rows(), 100);
  auto loop = checkDiskTopology(m.F, static_cast<int>(m.V.rows()));
  ASSERT_TRUE(loop.isOk()) << loop.status().toString();
  auto uv = tutteEmbedding(m.F, m.V);
  ASSERT_TRUE(uv.isOk()) << uv.status().toString();
  EmbeddingCheck const c = checkEmbedding(m.F, *uv, *loop);
  EXPECT_TRUE(c.valid);
  EXPECT_EQ(c.non_positive_faces, 0);
  EXPECT_EQ(c.boundary_intersections, 0);
  // Boundary vertices on the unit circle.
  for (int v : *loop) EXPECT_NEAR(uv->row(v).norm(), 1.0, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Param, BundledDisk,
                         ::testing::Values("mushroom-low.glb", "nefertiti-low.glb",
                                           "lion-head-low.glb"));

TEST(DiskTopology, BundledChartsHaveTheExpectedTopology) {
  for (char const* name : {"mushroom-low.glb", "nefertiti-low.glb", "lion-head-low.glb"}) {
    param_test::SimpleMesh m = loadGlb(dataPath(name));
    EXPECT_TRUE(checkDiskTopology(m.F, static_cast<int>(m.V.rows())).isOk()) << name;
  }
  // Removing an interior face punches a hole: two boundary loops, not a disk; filling it restores one.
  param_test::SimpleMesh holed = param_test::removeInteriorFace(loadGlb(dataPath("nefertiti-low.glb")));
  auto r = checkDiskTopology(holed.F, static_cast<int>(holed.V.rows()));
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("2 boundary loops"), std::string::npos) << r.status().message();
  param_test::SimpleMesh filled = fillHoles(holed);
  EXPECT_TRUE(checkDiskTopology(filled.F, static_cast<int>(filled.V.rows())).isOk());
}

TEST(DiskTopology, RejectsNonDisks) {
  // Closed tetrahedron.
  MatrixX3i tet(4, 3);
  tet << 0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2;
  auto r1 = checkDiskTopology(tet, 4);
  ASSERT_FALSE(r1.isOk());
  EXPECT_NE(r1.status().message().find("no boundary"), std::string::npos);
  // Two triangles sharing only a vertex (non-manifold vertex).
  MatrixX3i bow(2, 3);
  bow << 0, 1, 2, 0, 3, 4;
  EXPECT_FALSE(checkDiskTopology(bow, 5).isOk());
  // Annulus: a ring of 8 quads (16 triangles) between an inner and outer square.
  MatrixX3i ring(16, 3);
  for (int i = 0; i < 8; ++i) {
    int const a = i, b = (i + 1) % 8, c = 8 + i, d = 8 + (i + 1) % 8;
    ring.row(2 * i) << a, b, d;
    ring.row(2 * i + 1) << a, d, c;
  }
  auto r3 = checkDiskTopology(ring, 16);
  ASSERT_FALSE(r3.isOk());
  EXPECT_NE(r3.status().message().find("2 boundary loops"), std::string::npos)
      << r3.status().message();
  // Inconsistent orientation.
  MatrixX3i inc(2, 3);
  inc << 0, 1, 2, 0, 1, 3;
  EXPECT_FALSE(checkDiskTopology(inc, 4).isOk());
  // Unused vertex.
  MatrixX3i one(1, 3);
  one << 0, 1, 2;
  EXPECT_FALSE(checkDiskTopology(one, 4).isOk());
  EXPECT_TRUE(checkDiskTopology(one, 3).isOk());
  // Tutte on a non-disk reports the error.
  MatrixX3d V = MatrixX3d::Random(16, 3);
  EXPECT_FALSE(tutteEmbedding(ring, V).isOk());
}

TEST(EmbeddingCheck, DetectsFlipsAndBoundaryOverlap) {
  // Fan of 4 triangles around centre 4 inside the square 0..3.
  MatrixX3i F(4, 3);
  F << 0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4;
  MatrixX2d uv(5, 2);
  uv << 0, 0, 1, 0, 1, 1, 0, 1, 0.5, 0.5;
  std::vector<int> const loop = checkDiskTopology(F, 5).value();
  EXPECT_TRUE(checkEmbedding(F, uv, loop).valid);
  MatrixX2d flipped = uv;
  flipped.row(4) << 1.5, 0.5;  // centre beyond edge 1-2: face (1, 2, 4) flips
  EmbeddingCheck const c = checkEmbedding(F, flipped, loop);
  EXPECT_FALSE(c.valid);
  EXPECT_EQ(c.non_positive_faces, 1);
  flipped.row(4) << 2.0, 2.0;  // beyond corner 2: faces (1, 2, 4) and (2, 3, 4) flip
  EXPECT_EQ(checkEmbedding(F, flipped, loop).non_positive_faces, 2);
  MatrixX2d degenerate = uv;
  degenerate.row(4) << 0.5, 0.0;  // on edge 0-1: zero area
  EXPECT_EQ(checkEmbedding(F, degenerate, loop).non_positive_faces, 1);

  // Boundary polygons: a convex octagon is simple, a figure-eight is not.
  MatrixX2d poly(8, 2);
  for (int i = 0; i < 8; ++i) poly.row(i) << std::cos(i * M_PI / 4), std::sin(i * M_PI / 4);
  std::vector<int> b = {0, 1, 2, 3, 4, 5, 6, 7};
  EXPECT_EQ(countBoundaryIntersections(poly, b), 0);
  MatrixX2d eight(4, 2);
  eight << 0, 0, 1, 1, 1, 0, 0, 1;  // edges 0-1 and 2-3 cross
  EXPECT_EQ(countBoundaryIntersections(eight, {0, 1, 2, 3}), 1);
  MatrixX2d fold(3, 2);
  fold << 0, 0, 2, 0, 1, 0;  // degenerate: folds back onto itself
  EXPECT_GT(countBoundaryIntersections(fold, {0, 1, 2}), 0);
}

TEST(InjectiveStep, IsTheFirstRootOfTheAreaQuadratic) {
  MatrixX3i F(1, 3);
  F << 0, 1, 2;
  MatrixX2d uv(3, 2);
  uv << 0, 0, 1, 0, 0, 1;
  MatrixX2d dir = MatrixX2d::Zero(3, 2);
  dir.row(2) << 0, -1;  // apex moves down: area reaches 0 at t = 1
  EXPECT_NEAR(maxInjectiveStep(F, uv, dir), 1.0, 1e-15);
  // Rotation-like motion: det(U + tD) = 1 − t + t²·(−1)... vertex 1 up, vertex 2 right.
  dir.setZero();
  dir.row(1) << 0, 1;
  dir.row(2) << 1, 0;
  // U + tD = [[1, t], [t, 1]], det = 1 − t² → first root 1.
  EXPECT_NEAR(maxInjectiveStep(F, uv, dir), 1.0, 1e-15);
  dir.setZero();
  dir.row(2) << 0, 1;  // growing: never degenerates
  EXPECT_TRUE(std::isinf(maxInjectiveStep(F, uv, dir)));
}

}  // namespace
}  // namespace sigparam
