// atlas/atlas.h chartsAsLaidOut and allocateChartAreas: islands taken with the UVs they have,
// weighted by their scale-invariant energy (K_c^(1/2) for the constant metric) over a 3-D-area floor.
#include "sigparam/atlas/atlas.h"

#include <gtest/gtest.h>

#include <cmath>

#include "sigparam/metric/canonical_frame.h"

namespace sigparam {
namespace {

// Two unit squares (4 faces), island 0 with UVs 0.8 × its positions, island 1 with 0.2 ×, and
// the tensors of a constant metric with IMT_f = c_i·I (c_0 = 1, c_1 = 8): the signal varies √8
// times faster on island 1.
struct TwoSquares {
  Mesh mesh;
  FaceTensors tensors;
  ChartSet charts;
};

TwoSquares twoSquares() {
  TwoSquares t;
  Mesh& m = t.mesh;
  m.V.resize(8, 3);
  m.UV.resize(8, 2);
  for (int square = 0; square < 2; ++square) {
    for (int c = 0; c < 4; ++c) {
      int const v = 4 * square + c;
      double const x = c == 1 || c == 2 ? 1 : 0, y = c >= 2 ? 1 : 0;
      m.V.row(v) << x, y, 2.0 * square;
      double const s = square == 0 ? 0.8 : 0.2;
      m.UV.row(v) << s * x + 0.5 * square, s * y;
    }
  }
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7;
  for (int f = 0; f < 4; ++f) {
    CanonicalFrame const fr = canonicalTriangle(m.V.row(m.F(f, 0)).transpose(), m.V.row(m.F(f, 1)).transpose(),
                                                m.V.row(m.F(f, 2)).transpose());
    t.tensors.X.push_back(fr.edge_matrix);
    t.tensors.area.push_back(0.5);
    t.tensors.imt.push_back((f < 2 ? 1.0 : 8.0) * Eigen::Matrix2d::Identity());
    t.tensors.htilde.push_back(Eigen::Matrix3d::Zero());
  }
  t.charts.face_chart = {0, 0, 1, 1};
  t.charts.count = 2;
  return t;
}

TEST(ChartsAsLaidOut, KeepsTheUvsAndAllocatesByTheEnergyAtThem) {
  TwoSquares t = twoSquares();
  Result<ParameterizedCharts> r = chartsAsLaidOut(t.mesh, t.charts, t.tensors, Metric::kConstant, 0.05);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  ASSERT_EQ(r->charts.size(), 2u);
  for (int c = 0; c < 2; ++c) {
    ParameterizedChart const& pc = r->charts[c];
    EXPECT_EQ(pc.faces, (std::vector<int>{2 * c, 2 * c + 1}));
    ASSERT_EQ(pc.uv.rows(), 4);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(pc.uv.row(i), t.mesh.UV.row(pc.chart.vertex_source[i]));
  }
  // Constant metric on a similarity: J = X·U⁻¹ is 1/s times a rotation, so per face
  // tr(Jᵀ·c·I·J) = 2c/s², summed over 2 faces, times the UV area s²: K = 4c, whatever the scale.
  EXPECT_NEAR(r->charts[0].energy, 4.0, 1e-12);
  EXPECT_NEAR(r->charts[1].energy, 32.0, 1e-12);
  // weight = 0.05 · (3-D area share) + 0.95 · K^(1/2) / Σ K^(1/2)
  double const k0 = 2, k1 = std::sqrt(32.0);
  EXPECT_NEAR(r->charts[0].weight, 0.05 * 0.5 + 0.95 * k0 / (k0 + k1), 1e-12);
  EXPECT_NEAR(r->charts[1].weight, 0.05 * 0.5 + 0.95 * k1 / (k0 + k1), 1e-12);
}

TEST(ChartsAsLaidOut, AnIslandThatMeetsItselfKeepsBothUvsOfTheVertex) {
  TwoSquares t = twoSquares();
  // Move vertex 7 onto vertex 3's position: one 3-D point with two UVs in different islands; then
  // put both squares into one chart. Both UVs must survive (no welding by position).
  t.mesh.V.row(7) = t.mesh.V.row(3);
  t.charts.face_chart = {0, 0, 0, 0};
  t.charts.count = 1;
  Result<ParameterizedCharts> r = chartsAsLaidOut(t.mesh, t.charts, t.tensors, Metric::kStretch, 0.05);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_EQ(r->charts[0].uv.rows(), 8);
  EXPECT_NEAR(r->charts[0].weight, 1.0, 1e-15);
}

// An authored island with a degenerate UV triangle (here a fifth face whose UVs lie on a line)
// keeps the energy of its other faces: the degenerate face's infinite term is left out instead of
// voiding the island's claim on texels.
TEST(ChartsAsLaidOut, ADegenerateUvTriangleDoesNotVoidItsIsland) {
  TwoSquares t = twoSquares();
  Mesh& m = t.mesh;
  m.V.conservativeResize(9, 3);
  m.UV.conservativeResize(9, 2);
  m.V.row(8) << 0.5, -0.5, 0;
  m.UV.row(8) << 0.4, 0;  // on the segment from vertex 0's UV to vertex 1's
  m.F.conservativeResize(5, 3);
  m.F.row(4) << 0, 8, 1;
  CanonicalFrame const fr = canonicalTriangle(m.V.row(0).transpose(), m.V.row(8).transpose(), m.V.row(1).transpose());
  t.tensors.X.push_back(fr.edge_matrix);
  t.tensors.area.push_back(0.25);
  t.tensors.imt.push_back(Eigen::Matrix2d::Identity());
  t.tensors.htilde.push_back(Eigen::Matrix3d::Zero());
  t.charts.face_chart = {0, 0, 1, 1, 0};
  Result<ParameterizedCharts> r = chartsAsLaidOut(m, t.charts, t.tensors, Metric::kConstant, 0.05);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_NEAR(r->charts[0].energy, 4.0, 1e-12);
  EXPECT_NEAR(r->charts[1].energy, 32.0, 1e-12);
}

TEST(ChartsAsLaidOut, AnIslandWithoutUvAreaIsRefused) {
  TwoSquares t = twoSquares();
  for (int v = 4; v < 8; ++v) t.mesh.UV.row(v) << 0.7, 0.7;  // island 1 collapsed to a point
  Result<ParameterizedCharts> r = chartsAsLaidOut(t.mesh, t.charts, t.tensors, Metric::kConstant, 0.05);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("UV island 1"), std::string::npos) << r.status().toString();
  // Kept as it is (--uv keep), it needs no scale: energy 0, no error.
  Result<ParameterizedCharts> kept = chartsAsLaidOut(t.mesh, t.charts, t.tensors, Metric::kConstant, 0.05, false);
  ASSERT_TRUE(kept.isOk()) << kept.status().toString();
  EXPECT_EQ(kept->charts[1].energy, 0.0);
  t.mesh.UV.resize(0, 2);
  EXPECT_EQ(chartsAsLaidOut(t.mesh, t.charts, t.tensors, Metric::kConstant, 0.05).status().code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace sigparam
