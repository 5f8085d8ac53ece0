#include <gtest/gtest.h>

#include "core/signal/test_meshes.h"
#include "sigparam/signal/analytic_signal.h"
#include "sigparam/signal/vertex_attribute_signal.h"

namespace sigparam {
namespace {

TEST(AnalyticSignal, EvaluatesAtTheAffineCombination) {
  Mesh m = test::gridMesh(3, 2, 0, 1, 0, 1, false, 0.5, 0.1);
  AnalyticSignal s(m, 2, [](Eigen::Vector3d const& p, double* out) {
    out[0] = p.x() * p.y();
    out[1] = p.z();
  });
  EXPECT_EQ(s.channels(), 2);
  EXPECT_EQ(s.encoding().lo, std::vector<double>(2, 0.0));
  EXPECT_EQ(s.encoding().hi, std::vector<double>(2, 1.0));
  auto pts = test::randomPoints(m, 200, 7, 0.1);  // includes extrapolated points
  Eigen::MatrixXd many;
  s.evaluateMany(pts, many);
  ASSERT_EQ(many.rows(), 200);
  ASSERT_EQ(many.cols(), 2);
  for (size_t i = 0; i < pts.size(); ++i) {
    Eigen::Vector3d const p = test::pointOf(m, pts[i]);
    double out[2];
    s.evaluate(pts[i], out);
    EXPECT_DOUBLE_EQ(out[0], p.x() * p.y());
    EXPECT_DOUBLE_EQ(out[1], 0.5 * p.x() + 0.1);
    EXPECT_EQ(many(static_cast<Eigen::Index>(i), 0), out[0]);
    EXPECT_EQ(many(static_cast<Eigen::Index>(i), 1), out[1]);
  }
  AnalyticSignal enc(m, 1, [](Eigen::Vector3d const&, double* o) { o[0] = 0; },
                     SignalEncoding{"normal", {-1}, {1}});
  EXPECT_EQ(enc.encoding().kind, "normal");
  EXPECT_EQ(enc.encoding().lo[0], -1);
}

TEST(VertexAttributeSignal, InterpolatesAttributeAndColor) {
  Mesh m = test::gridMesh(4, 4, 0, 1, 0, 1, true);
  Eigen::MatrixXd attr(m.numVertices(), 2), color(m.numVertices(), 4);
  for (int v = 0; v < m.numVertices(); ++v) {
    double const x = m.V(v, 0), y = m.V(v, 1);
    attr.row(v) << 3 * x - y, 0.25 + x;
    color.row(v) << x, y, 0.5, 0.123;
  }
  m.attributes["_SIGNAL"] = attr;
  m.attributes["COLOR_0"] = color;
  auto a = makeVertexAttributeSignal(m, *parseSignalSpec("attribute:_SIGNAL"));
  ASSERT_TRUE(a.isOk()) << a.status().toString();
  auto c = makeVertexAttributeSignal(m, *parseSignalSpec("color"));
  ASSERT_TRUE(c.isOk());
  EXPECT_EQ((*a)->channels(), 2);
  EXPECT_EQ((*c)->channels(), 3);
  EXPECT_EQ((*a)->encoding().kind, "attribute:_SIGNAL");
  for (auto const& sp : test::randomPoints(m, 300, 3, 0.05)) {
    Eigen::Vector3d const p = test::pointOf(m, sp);
    double o[3];
    (*a)->evaluate(sp, o);
    EXPECT_NEAR(o[0], 3 * p.x() - p.y(), 1e-12);
    EXPECT_NEAR(o[1], 0.25 + p.x(), 1e-12);
    (*c)->evaluate(sp, o);
    EXPECT_NEAR(o[0], p.x(), 1e-12);
    EXPECT_NEAR(o[1], p.y(), 1e-12);
    EXPECT_NEAR(o[2], 0.5, 1e-12);
  }
  auto missing = makeVertexAttributeSignal(m, *parseSignalSpec("attribute:_NOPE"));
  ASSERT_FALSE(missing.isOk());
  EXPECT_NE(missing.status().message().find("target mesh"), std::string::npos);
}

TEST(VertexAttributeSignal, NormalIsRenormalized) {
  Mesh m = test::sphereMesh(4);
  Eigen::MatrixXd n = m.V;
  for (int v = 0; v < m.numVertices(); ++v) n.row(v) *= 1 + v % 3;  // not unit length
  m.attributes["NORMAL"] = n;
  auto s = makeVertexAttributeSignal(m, *parseSignalSpec("normal"));
  ASSERT_TRUE(s.isOk());
  EXPECT_EQ((*s)->encoding().lo, std::vector<double>(3, -1.0));
  for (auto const& sp : test::randomPoints(m, 300, 5)) {
    double o[3];
    (*s)->evaluate(sp, o);
    Eigen::Vector3d const got(o[0], o[1], o[2]);
    EXPECT_NEAR(got.norm(), 1.0, 1e-12);
    // Each vertex normal is renormalized before interpolation: the result is the unit
    // interpolation of the unit vertex normals (here the vertex positions).
    Eigen::Vector3d const expect = test::pointOf(m, sp).normalized();
    EXPECT_LT((got - expect).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace sigparam

namespace sigparam {
namespace {

// orderByFace: the points of a range by face, equal faces in their order, indices from the range's
// start.
TEST(OrderByFace, SortsARangeByFaceStably) {
  std::vector<SurfacePoint> pts;
  for (int f : {9, 3, 7, 3, 0, 7, 3, 5}) pts.push_back({f, Eigen::Vector3d(1, 0, 0)});
  EXPECT_EQ(orderByFace(pts, 0, pts.size(), 10), (std::vector<int>{4, 1, 3, 6, 7, 2, 5, 0}));
  EXPECT_EQ(orderByFace(pts, 2, 7, 10), (std::vector<int>{2, 1, 4, 0, 3}));  // faces 7 3 0 7 3
  EXPECT_TRUE(orderByFace(pts, 3, 3, 10).empty());
}

}  // namespace
}  // namespace sigparam
