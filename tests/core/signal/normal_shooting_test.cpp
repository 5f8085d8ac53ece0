#include "sigparam/signal/normal_shooting.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <cmath>
#include <iterator>
#include <limits>

#include "core/signal/test_glb.h"
#include "core/signal/test_meshes.h"
#include "sigparam/mesh/normals.h"
#include "sigparam/signal/vertex_attribute_signal.h"

namespace sigparam {
namespace {

// _SIGNAL = (2x + 3y − 1, x − y + 0.5), linear in position.
Eigen::Vector2d linearSignal(Eigen::Vector3d const& p) {
  return {2 * p.x() + 3 * p.y() - 1, p.x() - p.y() + 0.5};
}
void addLinearSignal(Mesh& m) {
  Eigen::MatrixXd a(m.numVertices(), 2);
  for (int v = 0; v < m.numVertices(); ++v) a.row(v) = linearSignal(m.V.row(v).transpose()).transpose();
  m.attributes["_SIGNAL"] = a;
}

std::unique_ptr<Signal> shoot(Mesh const& target, Mesh const& high, char const* kind,
                              ShootingOptions opt = {}) {
  auto r = makeShotSignal(target, high, *parseSignalSpec(kind), opt);
  EXPECT_TRUE(r.isOk()) << r.status().toString();
  return r.isOk() ? std::move(r).value() : nullptr;
}

TEST(NormalShooting, FlatPatchReturnsTheAttributeAtTheSamePoint) {
  Mesh target = test::gridMesh(2, 2, 0, 1, 0, 1, false);
  // Finer, other diagonals, larger than the target so extrapolated points also land on it.
  Mesh high = test::gridMesh(13, 11, -0.5, 1.5, -0.5, 1.5, true);
  addLinearSignal(high);
  auto s = shoot(target, high, "attribute:_SIGNAL");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->channels(), 2);
  EXPECT_EQ(s->encoding().kind, "attribute:_SIGNAL");
  auto pts = test::randomPoints(target, 2000, 11, 0.1);
  // Corners and edge points of the target (on high-mesh edges and vertices too).
  for (int f = 0; f < target.numFaces(); ++f)
    for (Eigen::Vector3d b : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0.5, 0.5, 0)})
      pts.push_back({f, b});
  Eigen::MatrixXd many;
  s->evaluateMany(pts, many);
  double max_err = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    Eigen::Vector2d const expect = linearSignal(test::pointOf(target, pts[i]));
    max_err = std::max(max_err, (many.row(static_cast<Eigen::Index>(i)).transpose() - expect).norm());
    double one[2];
    s->evaluate(pts[i], one);
    EXPECT_EQ(one[0], many(static_cast<Eigen::Index>(i), 0));
    EXPECT_EQ(one[1], many(static_cast<Eigen::Index>(i), 1));
  }
  std::printf("flat patch: max error %.3g\n", max_err);
  EXPECT_LT(max_err, 1e-9);
}

TEST(NormalShooting, TiltedOffsetPlaneHitsWithinDAndFallsBackBeyond) {
  // Target: the unit square in z = 0 (normals +z). High: the plane z = h + s·x over [-0.5,1.5]².
  // The vertical distance h + s·x exceeds D = 5% of the high box diagonal for large x: there the
  // closest point (the orthogonal projection, which moves x) must be used instead of the ray hit.
  double const s = 0.2, h = 0.05;
  Mesh target = test::gridMesh(2, 2, 0, 1, 0, 1, false);
  Mesh high = test::gridMesh(20, 20, -0.5, 1.5, -0.5, 1.5, true, s, h);
  addLinearSignal(high);
  double const D = 0.05 * boundingBoxDiagonal(high);
  auto sig = shoot(target, high, "attribute:_SIGNAL");
  ASSERT_TRUE(sig);
  int hits = 0, fallbacks = 0;
  for (auto const& sp : test::randomPoints(target, 3000, 5)) {
    Eigen::Vector3d const p = test::pointOf(target, sp);
    double const dist = h + s * p.x();
    if (std::abs(dist - D) < 1e-6) continue;  // too close to the threshold to call
    Eigen::Vector3d q;
    if (dist <= D) {
      q = Eigen::Vector3d(p.x(), p.y(), dist);
      ++hits;
    } else {
      Eigen::Vector3d const m(-s, 0, 1);  // plane m·x = h
      q = p - ((m.dot(p) - h) / m.squaredNorm()) * m;
      ++fallbacks;
    }
    double out[2];
    sig->evaluate(sp, out);
    Eigen::Vector2d const expect = linearSignal(q);
    EXPECT_NEAR(out[0], expect[0], 1e-9) << p.transpose();
    EXPECT_NEAR(out[1], expect[1], 1e-9) << p.transpose();
  }
  EXPECT_GT(hits, 500);
  EXPECT_GT(fallbacks, 500);

  // A larger max_distance_fraction makes every point a hit.
  ShootingOptions far;
  far.max_distance_fraction = 0.5;
  auto all_hits = shoot(target, high, "attribute:_SIGNAL", far);
  for (auto const& sp : test::randomPoints(target, 200, 6)) {
    Eigen::Vector3d const p = test::pointOf(target, sp);
    double out[2];
    all_hits->evaluate(sp, out);
    Eigen::Vector2d const expect = linearSignal(Eigen::Vector3d(p.x(), p.y(), h + s * p.x()));
    EXPECT_NEAR(out[0], expect[0], 1e-9);
  }
}

// Two parallel sheets at z = z_a (value 10) and z = z_b (value 20).
Mesh twoSheets(double z_a, double z_b) {
  Mesh a = test::gridMesh(3, 3, -1, 2, -1, 2, false, 0, z_a);
  Mesh b = test::gridMesh(4, 4, -1, 2, -1, 2, true, 0, z_b);
  Mesh m;
  m.V.resize(a.numVertices() + b.numVertices(), 3);
  m.V << a.V, b.V;
  m.F.resize(a.numFaces() + b.numFaces(), 3);
  m.F << a.F, (b.F.array() + a.numVertices()).matrix();
  Eigen::MatrixXd val(m.numVertices(), 1);
  val.topRows(a.numVertices()).setConstant(10);
  val.bottomRows(b.numVertices()).setConstant(20);
  m.attributes["_SIGNAL"] = val;
  return m;
}

TEST(NormalShooting, NearerOfPlusAndMinusNormalWins) {
  Mesh target = test::gridMesh(2, 2, 0, 1, 0, 1, false);
  auto pts = test::randomPoints(target, 300, 2);
  struct Case {
    double z_a, z_b, expect;
  };
  for (Case c : {Case{0.03, -0.02, 20}, Case{0.02, -0.03, 10}, Case{-0.01, -0.04, 10},
                 Case{0.05, 0.01, 20}}) {
    auto s = shoot(target, twoSheets(c.z_a, c.z_b), "attribute:_SIGNAL");
    ASSERT_TRUE(s);
    Eigen::MatrixXd out;
    s->evaluateMany(pts, out);
    for (Eigen::Index i = 0; i < out.rows(); ++i) ASSERT_NEAR(out(i, 0), c.expect, 1e-12) << c.z_a << " " << c.z_b;
  }
}

TEST(NormalShooting, ZeroNormalFallsBackToTheClosestPoint) {
  // Target: one triangle and its reverse on copies of the same positions: the welded area-weighted
  // normals cancel (zero everywhere), so no ray is shot and the closest point is taken even though
  // the high plane lies straight above within D.
  Mesh target;
  target.V.resize(6, 3);
  target.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0;
  target.F.resize(2, 3);
  target.F << 0, 1, 2, 3, 5, 4;
  double const s = 0.1, h = 0.02;
  Mesh high = test::gridMesh(10, 10, -0.5, 1.5, -0.5, 1.5, false, s, h);
  addLinearSignal(high);
  ASSERT_LT(h + s, 0.05 * boundingBoxDiagonal(high));  // a vertical ray would hit within D
  auto sig = shoot(target, high, "attribute:_SIGNAL");
  ASSERT_TRUE(sig);
  for (auto const& sp : test::randomPoints(target, 500, 8)) {
    Eigen::Vector3d const p = test::pointOf(target, sp);
    Eigen::Vector3d const m(-s, 0, 1);
    Eigen::Vector3d const q = p - ((m.dot(p) - h) / m.squaredNorm()) * m;
    double out[2];
    sig->evaluate(sp, out);
    Eigen::Vector2d const expect = linearSignal(q);
    EXPECT_NEAR(out[0], expect[0], 1e-9);
    EXPECT_NEAR(out[1], expect[1], 1e-9);
  }
}

TEST(NormalShooting, TargetEqualToHighReturnsTheAttributeAtTheSamePoint) {
  Mesh m;
  std::string err;
  ASSERT_TRUE(test::loadTestGlb(test::testDataPath("lion-head-high.glb"), &m, &err)) << err;
  addLinearSignal(m);
  auto pts = test::randomPoints(m, 20000, 9);
  for (char const* kind : {"normal", "attribute:_SIGNAL"}) {
    auto shot = shoot(m, m, kind);
    auto self = makeVertexAttributeSignal(m, *parseSignalSpec(kind));
    ASSERT_TRUE(shot && self.isOk());
    Eigen::MatrixXd a, b;
    shot->evaluateMany(pts, a);
    (*self)->evaluateMany(pts, b);
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9) << kind;
  }
}

TEST(NormalShooting, SphereNormalsMatchTheAnalyticNormal) {
  Mesh target = test::sphereMesh(4);   // 128 faces, far from the sphere between vertices
  Mesh high = test::sphereMesh(48);    // 18432 faces
  Mesh high_with_normals = high;
  high_with_normals.attributes["NORMAL"] = high.V;  // exact sphere normals at the vertices
  target.attributes["NORMAL"] = Eigen::MatrixXd::Constant(target.numVertices(), 3, 1.0);  // ignored
  auto pts = test::randomPoints(target, 5000, 4);
  for (Mesh const* h : {&high_with_normals, &high}) {  // the second uses angle-weighted normals
    auto s = shoot(target, *h, "normal");
    ASSERT_TRUE(s);
    EXPECT_EQ(s->encoding().kind, "normal");
    Eigen::MatrixXd out;
    s->evaluateMany(pts, out);
    double max_angle = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      Eigen::Vector3d const got = out.row(static_cast<Eigen::Index>(i)).transpose();
      ASSERT_NEAR(got.norm(), 1.0, 1e-12);
      // The ray along the interpolated area-weighted normal is nearly radial: the analytic normal
      // at the hit is close to the direction of p.
      Eigen::Vector3d const radial = test::pointOf(target, pts[i]).normalized();
      max_angle = std::max(max_angle, std::acos(std::min(1.0, got.dot(radial))));
    }
    std::printf("sphere (%s): max angle to the radial direction %.3g rad\n",
                h == &high ? "angle-weighted normals" : "NORMAL", max_angle);
    EXPECT_LT(max_angle, 0.005) << (h == &high ? "angle-weighted" : "NORMAL");
  }
}

TEST(NormalShooting, LionHeadLowAgainstHigh) {
  Mesh low, high;
  std::string err;
  ASSERT_TRUE(test::loadTestGlb(test::testDataPath("lion-head-low.glb"), &low, &err)) << err;
  ASSERT_TRUE(test::loadTestGlb(test::testDataPath("lion-head-high.glb"), &high, &err)) << err;
  auto s = shoot(low, high, "normal");
  ASSERT_TRUE(s);
  auto own = makeVertexAttributeSignal(low, *parseSignalSpec("normal"));
  ASSERT_TRUE(own.isOk());
  auto pts = test::randomPoints(low, 20000, 1);
  Eigen::MatrixXd shot, mine;
  s->evaluateMany(pts, shot);
  (*own)->evaluateMany(pts, mine);
  double sum = 0, max_len_err = 0;
  for (Eigen::Index i = 0; i < shot.rows(); ++i) {
    max_len_err = std::max(max_len_err, std::abs(shot.row(i).norm() - 1));
    sum += shot.row(i).dot(mine.row(i));
  }
  double const mean_dot = sum / static_cast<double>(shot.rows());
  RecordProperty("mean_dot", std::to_string(mean_dot));
  std::printf("lion-head low vs high: mean dot %.5f\n", mean_dot);
  EXPECT_LT(max_len_err, 1e-12);
  EXPECT_GT(mean_dot, 0.95);
}

TEST(NormalShooting, ThreadCountDoesNotChangeResults) {
  Mesh low, high;
  std::string err;
  ASSERT_TRUE(test::loadTestGlb(test::testDataPath("mushroom-low.glb"), &low, &err)) << err;
  ASSERT_TRUE(test::loadTestGlb(test::testDataPath("mushroom-high.glb"), &high, &err)) << err;
  auto pts = test::randomPoints(low, 10000, 3, 0.05);
  ShootingOptions one, three;
  three.threads = 3;
  Eigen::MatrixXd a, b;
  shoot(low, high, "normal", one)->evaluateMany(pts, a);
  shoot(low, high, "normal", three)->evaluateMany(pts, b);
  EXPECT_EQ(a, b);
}

TEST(NormalShooting, Errors) {
  Mesh target = test::gridMesh(2, 2, 0, 1, 0, 1, false);
  Mesh high = test::gridMesh(4, 4, 0, 1, 0, 1, true);
  auto missing = makeShotSignal(target, high, *parseSignalSpec("attribute:_FOO"));
  ASSERT_FALSE(missing.isOk());
  EXPECT_EQ(missing.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing.status().message().find("'_FOO'"), std::string::npos);
  EXPECT_NE(missing.status().message().find("high-resolution mesh"), std::string::npos);
  auto color = makeShotSignal(target, high, *parseSignalSpec("color"));
  ASSERT_FALSE(color.isOk());
  EXPECT_NE(color.status().message().find("COLOR_0"), std::string::npos);
  ShootingOptions bad;
  bad.max_distance_fraction = -1;
  EXPECT_FALSE(makeShotSignal(target, high, *parseSignalSpec("normal"), bad).isOk());
  Mesh flat = high;
  flat.V.col(1).setZero();  // every triangle degenerate
  auto degenerate = makeShotSignal(target, flat, *parseSignalSpec("normal"));
  ASSERT_FALSE(degenerate.isOk());
  EXPECT_NE(degenerate.status().message().find("non-degenerate"), std::string::npos);
}

TEST(NormalShooting, DegenerateHighTrianglesAreIgnored) {
  Mesh target = test::gridMesh(2, 2, 0, 1, 0, 1, false);
  Mesh high = test::gridMesh(6, 6, -0.5, 1.5, -0.5, 1.5, true);
  addLinearSignal(high);
  // A degenerate sliver at z = 0.01 (three collinear points) carrying a wild value.
  int const base = high.numVertices();
  high.V.conservativeResize(base + 3, 3);
  high.V.row(base) << 0, 0.5, 0.01;
  high.V.row(base + 1) << 1, 0.5, 0.01;
  high.V.row(base + 2) << 0.5, 0.5, 0.01;
  high.F.conservativeResize(high.numFaces() + 1, 3);
  high.F.row(high.numFaces() - 1) << base, base + 1, base + 2;
  high.attributes["_SIGNAL"].conservativeResize(base + 3, 2);
  high.attributes["_SIGNAL"].bottomRows(3).setConstant(1000);
  auto s = shoot(target, high, "attribute:_SIGNAL");
  // Points exactly under the sliver's line y = 0.5.
  for (double x : {0.1, 0.3, 0.5, 0.7, 0.9}) {
    // Face 0 of the 2x2 grid is (v00, v10, v11) of cell (0,0); find a point with y = 0.5 via a
    // face of the cell row j = 0 or 1: use the face whose corners span y = 0.5.
    for (int f = 0; f < target.numFaces(); ++f) {
      Eigen::Vector3d const a = target.V.row(target.F(f, 0)), b = target.V.row(target.F(f, 1)),
                            c = target.V.row(target.F(f, 2));
      Eigen::Matrix3d M;
      M << a.x(), b.x(), c.x(), a.y(), b.y(), c.y(), 1, 1, 1;
      Eigen::Vector3d const w = M.inverse() * Eigen::Vector3d(x, 0.5, 1);
      if (w.minCoeff() < 0) continue;
      double out[2];
      s->evaluate({f, w}, out);
      Eigen::Vector2d const expect = linearSignal(Eigen::Vector3d(x, 0.5, 0));
      EXPECT_NEAR(out[0], expect[0], 1e-9);
      EXPECT_NEAR(out[1], expect[1], 1e-9);
    }
  }
}

}  // namespace
}  // namespace sigparam

namespace sigparam {
namespace {

// shotStatistics on a target 0.1 below a parallel plane: an absolute bound above 0.1 finds every
// shot, one below it none (all fall back to the closest point, also at 0.1); a signal that is not
// a shot is refused.
TEST(ShotStatistics, AParallelPlaneAtAKnownDistance) {
  Mesh const target = test::gridMesh(4, 4, 0, 1, 0, 1, false);
  Mesh high = test::gridMesh(8, 8, -0.5, 1.5, -0.5, 1.5, true, 0, 0.1);
  addLinearSignal(high);
  auto const points = test::randomPoints(target, 2000, 3);
  for (double bound : {0.2, 0.05}) {
    ShootingOptions o;
    o.max_distance = bound;
    auto sig = shoot(target, high, "attribute:_SIGNAL", o);
    ASSERT_TRUE(sig);
    for (int threads : {1, 2}) {
      auto st = shotStatistics(*sig, points, threads);
      ASSERT_TRUE(st.isOk()) << st.status().toString();
      EXPECT_EQ(st->points, 2000);
      EXPECT_DOUBLE_EQ(st->bound, bound);
      EXPECT_EQ(st->missed, bound > 0.1 ? 0 : 2000) << bound;
      ASSERT_EQ(st->distance_quantiles.size(), std::size(kShotQuantiles));
      for (double d : st->distance_quantiles) EXPECT_NEAR(d, 0.1, 1e-12);
    }
  }
  ShootingOptions fraction;  // 5 % of the high plane's diagonal (2√2): 0.141 > 0.1
  auto sig = shoot(target, high, "attribute:_SIGNAL", fraction);
  EXPECT_EQ(shotStatistics(*sig, points)->missed, 0);
  auto own = makeVertexAttributeSignal(high, *parseSignalSpec("attribute:_SIGNAL"));
  ASSERT_TRUE(own.isOk());
  EXPECT_EQ(shotStatistics(**own, points).status().code(), StatusCode::kInvalidArgument);
  ShootingOptions bad;
  bad.max_distance = std::numeric_limits<double>::infinity();
  EXPECT_EQ(makeShotSignal(target, high, *parseSignalSpec("attribute:_SIGNAL"), bad).status().code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace sigparam
