// signal/triangle_bvh.h (internal): on a mesh large enough that the subtrees below the top levels
// are built at once (fandisk-high, 207,136 triangles), the nearest line hit and the closest point
// are those of a brute-force search over every triangle, and the hierarchy answers the same for
// any build thread count.
#include "signal/triangle_bvh.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <random>

#include "core/signal/test_glb.h"

namespace sigparam::detail {
namespace {

struct BruteLine {
  bool hit = false;
  double abs_t = std::numeric_limits<double>::infinity();
};

// The smallest |t| of the line p + t·d meeting a triangle within |t| <= t_max (Möller–Trumbore,
// written independently of the hierarchy's, edges included with a small tolerance).
BruteLine bruteLine(Mesh const& m, Eigen::Vector3d const& p, Eigen::Vector3d const& d, double t_max) {
  BruteLine best;
  for (int f = 0; f < m.numFaces(); ++f) {
    Eigen::Vector3d const a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    Eigen::Vector3d const e1 = b - a, e2 = c - a, pv = d.cross(e2);
    double const det = e1.dot(pv);
    if (det == 0 || !(e1.cross(e2).norm() > 0)) continue;
    Eigen::Vector3d const tv = p - a, qv = tv.cross(e1);
    double const u = tv.dot(pv) / det, v = d.dot(qv) / det;
    if (u < -1e-12 || v < -1e-12 || u + v > 1 + 1e-12) continue;
    double const t = std::abs(e2.dot(qv) / det);
    if (t <= t_max && t < best.abs_t) best = {true, t};
  }
  return best;
}

// The squared distance from p to the surface, by projecting onto each triangle's plane and else its
// edges.
double bruteClosest2(Mesh const& m, Eigen::Vector3d const& p) {
  double best = std::numeric_limits<double>::infinity();
  auto segment2 = [&](Eigen::Vector3d const& a, Eigen::Vector3d const& b) {
    Eigen::Vector3d const ab = b - a;
    double const s = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    return (a + s * ab - p).squaredNorm();
  };
  for (int f = 0; f < m.numFaces(); ++f) {
    Eigen::Vector3d const a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    Eigen::Vector3d const n = (b - a).cross(c - a);
    if (!(n.norm() > 0)) continue;
    Eigen::Vector3d const q = p - n.dot(p - a) / n.squaredNorm() * n;
    Eigen::Vector3d const w0 = (b - q).cross(c - q), w1 = (c - q).cross(a - q), w2 = (a - q).cross(b - q);
    double d2;
    if (w0.dot(n) >= 0 && w1.dot(n) >= 0 && w2.dot(n) >= 0) {
      d2 = (q - p).squaredNorm();
    } else {
      d2 = std::min({segment2(a, b), segment2(b, c), segment2(c, a)});
    }
    best = std::min(best, d2);
  }
  return best;
}

TEST(TriangleBvh, ASplitBuildAnswersAsBruteForceWhateverTheThreads) {
  Mesh high;
  std::string err;
  ASSERT_TRUE(test::loadTestGlb(test::testDataPath("fandisk-high.glb"), &high, &err)) << err;
  ASSERT_GT(high.numFaces(), 100000);
  TriangleBvh one, two;
  one.build(high.V, high.F, 1);
  two.build(high.V, high.F, 2);
  ASSERT_EQ(one.numTriangles(), two.numTriangles());
  Eigen::Vector3d const lo = high.V.colwise().minCoeff(), hi = high.V.colwise().maxCoeff();
  double const diag = (hi - lo).norm();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  int hits = 0;
  for (int q = 0; q < 60; ++q) {
    Eigen::Vector3d p, d;
    for (int k = 0; k < 3; ++k) p[k] = lo[k] + u(rng) * (hi[k] - lo[k]);
    for (int k = 0; k < 3; ++k) d[k] = u(rng) - 0.5;
    d.normalize();
    double const t_max = (q % 2 == 0 ? 0.05 : 1.0) * diag;
    TriangleHit h1, h2;
    bool const f1 = one.nearestLineHit(p, d, t_max, &h1), f2 = two.nearestLineHit(p, d, t_max, &h2);
    BruteLine const want = bruteLine(high, p, d, t_max);
    ASSERT_EQ(f1, want.hit) << "query " << q;
    ASSERT_EQ(f2, f1) << "query " << q;
    if (f1) {
      ++hits;
      EXPECT_NEAR(std::abs(h1.t), want.abs_t, 1e-12 * diag) << "query " << q;
      EXPECT_EQ(h1.face, h2.face);
      EXPECT_EQ(h1.t, h2.t);
    }
    TriangleHit c1, c2;
    ASSERT_TRUE(one.closestPoint(p, &c1) && two.closestPoint(p, &c2));
    EXPECT_NEAR(c1.t, bruteClosest2(high, p), 1e-12 * diag * diag) << "query " << q;
    EXPECT_EQ(c1.face, c2.face);
    EXPECT_EQ(c1.t, c2.t);
  }
  EXPECT_GE(hits, 10);  // the lines meet the surface often enough to test the hits
}

}  // namespace
}  // namespace sigparam::detail
