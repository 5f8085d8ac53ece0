#include "sigparam/metric/canonical_frame.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/metric/metric_test_util.h"
#include "sigparam/mesh/topology.h"

namespace sigparam {
namespace {

// A bumpy height field, so the unfolded neighbours are not coplanar in 3-D.
Mesh bumpyPatch() {
  Mesh m = testing_metric::unitSquare(6);
  for (int v = 0; v < m.numVertices(); ++v) {
    double const x = m.V(v, 0), y = m.V(v, 1);
    m.V(v, 2) = 0.3 * std::sin(3 * x) * std::cos(2 * y) + 0.1 * x * y;
  }
  return m;
}

TEST(CanonicalFrame, TrianglePreservesEdgeLengthsAndOrientation) {
  Eigen::Vector3d const p0(0.1, 0.2, 0.3), p1(1.0, -0.5, 0.7), p2(0.4, 0.9, -0.2);
  CanonicalFrame const fr = canonicalTriangle(p0, p1, p2);
  ASSERT_TRUE(fr.valid);
  EXPECT_EQ(fr.x[0], Eigen::Vector2d(0, 0));
  EXPECT_NEAR(fr.x[1].y(), 0.0, 0.0);
  EXPECT_GT(fr.x[1].x(), 0.0);
  EXPECT_GT(fr.x[2].y(), 0.0);
  EXPECT_NEAR((fr.x[1] - fr.x[0]).norm(), (p1 - p0).norm(), 1e-14);
  EXPECT_NEAR((fr.x[2] - fr.x[0]).norm(), (p2 - p0).norm(), 1e-14);
  EXPECT_NEAR((fr.x[2] - fr.x[1]).norm(), (p2 - p1).norm(), 1e-14);
  Eigen::Matrix2d X;
  X << fr.x[1] - fr.x[0], fr.x[2] - fr.x[0];
  EXPECT_TRUE(fr.edge_matrix.isApprox(X, 1e-15));
  // The 3-D axes reproduce the corners.
  EXPECT_TRUE((p0 + fr.axis[0] * fr.x[2].x() + fr.axis[1] * fr.x[2].y()).isApprox(p2, 1e-14));
  EXPECT_NEAR(fr.axis[0].dot(fr.axis[1]), 0.0, 1e-15);
}

TEST(CanonicalFrame, DegenerateTriangleIsInvalid) {
  Eigen::Vector3d const a(0, 0, 0), b(1, 1, 1);
  EXPECT_FALSE(canonicalTriangle(a, b, Eigen::Vector3d(2, 2, 2)).valid);
  EXPECT_FALSE(canonicalTriangle(a, a, b).valid);
}

TEST(CanonicalFrame, UnfoldedNeighboursKeepDistancesAndLieAcrossTheEdge) {
  Mesh const m = bumpyPatch();
  std::vector<int> const weld = weldByPosition(m);
  FaceAdjacency const adj = faceAdjacency(m, weld);
  int checked = 0;
  for (int f = 0; f < m.numFaces(); ++f) {
    CanonicalFrame const fr = canonicalFrame(m, adj, weld, f);
    ASSERT_TRUE(fr.valid);
    for (int i = 0; i < 3; ++i) {
      int const n = adj.neighbour[f][i];
      EXPECT_EQ(fr.has_neighbour[i], n >= 0);
      if (n < 0) continue;
      Eigen::Vector3d const q = m.V.row(m.F(n, adj.neighbour_edge[f][i])).transpose();
      int const a = m.F(f, (i + 1) % 3), b = m.F(f, (i + 2) % 3);
      EXPECT_NEAR((fr.unfolded[i] - fr.x[(i + 1) % 3]).norm(),
                  (q - m.V.row(a).transpose()).norm(), 1e-13);
      EXPECT_NEAR((fr.unfolded[i] - fr.x[(i + 2) % 3]).norm(),
                  (q - m.V.row(b).transpose()).norm(), 1e-13);
      // Opposite side of the shared edge from f's own corner i.
      Eigen::Vector2d const e = fr.x[(i + 2) % 3] - fr.x[(i + 1) % 3];
      auto side = [&](Eigen::Vector2d const& p) {
        Eigen::Vector2d const d = p - fr.x[(i + 1) % 3];
        return e.x() * d.y() - e.y() * d.x();
      };
      EXPECT_LT(side(fr.unfolded[i]) * side(fr.x[i]), 0.0);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 3 * m.numFaces() - adj.boundary_edges);
}

}  // namespace
}  // namespace sigparam
