#include "sigparam/eval/atlas_check.h"

#include <gtest/gtest.h>

#include <cmath>

namespace sigparam {
namespace {

// Appends a quad chart (two triangles) with UV corners [u0,u1] x [v0,v1] and 3-D positions
// (u, v, z); `diagonal_up` picks the diagonal (u0,v1)-(u1,v0) instead of (u0,v0)-(u1,v1).
void addQuad(Mesh& m, double u0, double v0, double u1, double v1, double z,
             bool diagonal_up = false) {
  int const b = m.numVertices();
  m.V.conservativeResize(b + 4, 3);
  m.UV.conservativeResize(b + 4, 2);
  double const uv[4][2] = {{u0, v0}, {u1, v0}, {u1, v1}, {u0, v1}};
  for (int k = 0; k < 4; ++k) {
    m.UV.row(b + k) << uv[k][0], uv[k][1];
    m.V.row(b + k) << uv[k][0], uv[k][1], z;
  }
  int const f = m.numFaces();
  m.F.conservativeResize(f + 2, 3);
  if (diagonal_up) {
    m.F.row(f) << b, b + 1, b + 3;
    m.F.row(f + 1) << b + 1, b + 2, b + 3;
  } else {
    m.F.row(f) << b, b + 1, b + 2;
    m.F.row(f + 1) << b, b + 2, b + 3;
  }
}

Mesh emptyMesh() {
  Mesh m;
  m.V.resize(0, 3);
  m.UV.resize(0, 2);
  m.F.resize(0, 3);
  return m;
}

TEST(AtlasCheck, ValidAtlasReportsNoDefects) {
  Mesh m = emptyMesh();
  addQuad(m, 0.0, 0.0, 0.5, 1.0, 0.0);
  addQuad(m, 0.5, 0.0, 1.0, 0.5, 1.0);  // touches the first chart along u = 0.5
  AtlasCheck c = checkAtlas(m, 16, 16);
  EXPECT_TRUE(c.valid());
  EXPECT_EQ(c.charts, 2);
  EXPECT_EQ(c.flipped_triangles, 0);
  EXPECT_EQ(c.overlapping_texels, 0);
  EXPECT_EQ(c.out_of_range_uvs, 0);
  EXPECT_EQ(c.non_finite, 0);
  EXPECT_NEAR(c.utilization, 0.75, 1e-12);
  EXPECT_NEAR(c.coverage, 0.75, 1e-12);  // 16 x 16 centres: 8 columns full + 8 columns half
  EXPECT_NEAR(c.stretch, 1.0, 1e-12);    // both charts isometric at the same scale
  AtlasCheck c2 = checkAtlas(m, 16, 16, AtlasCheckOptions{2});
  EXPECT_EQ(c2.coverage, c.coverage);
}

TEST(AtlasCheck, SeamVerticesWithEqualPositionAndUvAreOneChart) {
  Mesh m = emptyMesh();
  addQuad(m, 0.1, 0.1, 0.9, 0.9, 0.0);
  // Split face 1 onto its own copies of its vertices (same POSITION and UV): still one chart.
  int const b = m.numVertices();
  m.V.conservativeResize(b + 3, 3);
  m.UV.conservativeResize(b + 3, 2);
  for (int k = 0; k < 3; ++k) {
    m.V.row(b + k) = m.V.row(m.F(1, k));
    m.UV.row(b + k) = m.UV.row(m.F(1, k));
  }
  m.V(b, 2) = -0.0;  // -0.0 == +0.0
  m.F.row(1) << b, b + 1, b + 2;
  EXPECT_EQ(checkAtlas(m, 8, 8).charts, 1);
  // A different UV on the copies (a UV seam) makes two charts.
  m.UV(b, 0) += 1e-9;
  m.UV(b + 1, 0) += 1e-9;
  EXPECT_EQ(checkAtlas(m, 8, 8).charts, 2);
}

TEST(AtlasCheck, DetectsAFlippedTriangle) {
  // A fan of 4 triangles around a centre vertex; moving the centre below the bottom edge flips one.
  Mesh m;
  m.V.resize(5, 3);
  m.UV.resize(5, 2);
  m.UV << 0.5, 0.5, 0.1, 0.1, 0.9, 0.1, 0.9, 0.9, 0.1, 0.9;
  for (int v = 0; v < 5; ++v) m.V.row(v) << m.UV(v, 0), m.UV(v, 1), 0;
  m.F.resize(4, 3);
  m.F << 0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1;
  AtlasCheck ok = checkAtlas(m, 32, 32);
  EXPECT_TRUE(ok.valid());
  EXPECT_EQ(ok.flipped_triangles, 0);
  m.UV.row(0) << 0.5, 0.05;
  AtlasCheck bad = checkAtlas(m, 32, 32);
  EXPECT_FALSE(bad.valid());
  EXPECT_EQ(bad.flipped_triangles, 1);
  EXPECT_EQ(bad.degenerate_triangles, 0);
  EXPECT_EQ(bad.charts, 1);
  // Reversing every face's orientation still flags exactly the one minority face.
  for (int f = 0; f < 4; ++f) std::swap(m.F(f, 1), m.F(f, 2));
  EXPECT_EQ(checkAtlas(m, 32, 32).flipped_triangles, 1);
  // A degenerate triangle (zero UV area) counts as flipped.
  m.UV.row(0) << 0.5, 0.1;  // on the bottom edge: face (0, 1, 2) has zero area
  AtlasCheck deg = checkAtlas(m, 32, 32);
  EXPECT_EQ(deg.flipped_triangles, 1);
  EXPECT_EQ(deg.degenerate_triangles, 1);
}

// Brute-force count of texel centres strictly inside a quad of each of two charts.
TEST(AtlasCheck, DetectsOverlappingCharts) {
  Mesh m = emptyMesh();
  addQuad(m, 0.1, 0.1, 0.6, 0.6, 0.0, /*diagonal_up=*/true);
  addQuad(m, 0.4, 0.4, 0.9, 0.9, 1.0, /*diagonal_up=*/true);
  AtlasCheck c = checkAtlas(m, 10, 10);
  // Centres 0.45 and 0.55 in both axes lie strictly inside both quads (the diagonals u + v = 0.7
  // and 1.3 avoid them): 4 texels.
  EXPECT_EQ(c.overlapping_texels, 4);
  EXPECT_EQ(c.flipped_triangles, 0);
  EXPECT_FALSE(c.valid());
  // At 100 x 100: centres strictly inside [0.4, 0.6]^2: 20 x 20, minus those on a diagonal (none:
  // u + v = 0.7 needs u, v <= 0.3).
  EXPECT_EQ(checkAtlas(m, 100, 100).overlapping_texels, 400);
}

// A strip (one chart, consistent orientation) wound 1.25 times around a centre: its last quads lie
// on top of its first ones without sharing a UV vertex with them (3-D positions differ).
TEST(AtlasCheck, DetectsASameChartFold) {
  Mesh m = emptyMesh();
  int const stations = 11;  // 0, 45, ..., 450 degrees
  m.V.resize(2 * stations, 3);
  m.UV.resize(2 * stations, 2);
  for (int s = 0; s < stations; ++s) {
    double const a = M_PI / 4 * s;
    m.UV.row(2 * s) << 0.5 + 0.15 * std::cos(a), 0.5 + 0.15 * std::sin(a);
    m.UV.row(2 * s + 1) << 0.5 + 0.4 * std::cos(a), 0.5 + 0.4 * std::sin(a);
    m.V.row(2 * s) << s, 0, 0;
    m.V.row(2 * s + 1) << s, 1, 0;
  }
  m.F.resize(2 * (stations - 1), 3);
  for (int s = 0; s + 1 < stations; ++s) {
    m.F.row(2 * s) << 2 * s, 2 * s + 1, 2 * s + 3;
    m.F.row(2 * s + 1) << 2 * s, 2 * s + 3, 2 * s + 2;
  }
  AtlasCheck c = checkAtlas(m, 64, 64);
  EXPECT_EQ(c.charts, 1);
  EXPECT_EQ(c.flipped_triangles, 0);
  EXPECT_GT(c.overlapping_texels, 100);  // two quads of the ring, ~2/8 of its area
  // One full turn only (stations 0..8, 360 degrees; the last station coincides in UV with the first
  // but is another UV vertex): no overlap.
  Mesh ring = m;
  ring.F.conservativeResize(16, 3);
  AtlasCheck r = checkAtlas(ring, 64, 64);
  EXPECT_EQ(r.overlapping_texels, 0);
  EXPECT_TRUE(r.valid());
}

TEST(AtlasCheck, DetectsOutOfRangeAndNonFiniteCoordinates) {
  Mesh m = emptyMesh();
  addQuad(m, 0.0, 0.0, 1.0, 1.0, 0.0);
  m.UV(2, 0) = 1.0 + 5e-7;  // within tolerance
  EXPECT_EQ(checkAtlas(m, 8, 8).out_of_range_uvs, 0);
  m.UV(2, 0) = 1.01;
  m.UV(0, 1) = -0.5;
  AtlasCheck c = checkAtlas(m, 8, 8);
  EXPECT_EQ(c.out_of_range_uvs, 2);
  EXPECT_FALSE(c.valid());
  m.UV(1, 1) = std::nan("");
  m.V(3, 0) = INFINITY;
  AtlasCheck n = checkAtlas(m, 8, 8);
  EXPECT_EQ(n.non_finite, 2);
  EXPECT_FALSE(n.valid());
}

TEST(AtlasCheck, StretchIsOneForIsometryUpToScaleAndKnownOtherwise) {
  // A curved-free but rotated and scaled isometry of an irregular planar mesh.
  Mesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 2, 0, 0, 2.5, 1.5, 0, 0.5, 2, 0, -0.5, 1, 0;
  m.F.resize(3, 3);
  m.F << 0, 1, 2, 0, 2, 3, 0, 3, 4;
  m.UV.resize(5, 2);
  double const th = 0.7, s = 0.2;
  for (int v = 0; v < 5; ++v) {
    double x = m.V(v, 0), y = m.V(v, 1);
    m.UV.row(v) << 0.4 + s * (std::cos(th) * x - std::sin(th) * y),
        0.1 + s * (std::sin(th) * x + std::cos(th) * y);
  }
  AtlasCheck c = checkAtlas(m, 64, 64);
  EXPECT_NEAR(c.stretch, 1.0, 1e-12);
  // A non-square texture measures in texel units: u*128 vs v*64 is an anisotropic map with
  // aspect a = 2, stretch^2 = (a + 1/a) / 2 = 1.25.
  EXPECT_NEAR(checkAtlas(m, 128, 64).stretch, std::sqrt(1.25), 1e-12);
  // The same anisotropy in the UVs themselves.
  Mesh a = m;
  for (int v = 0; v < 5; ++v)
    a.UV(v, 0) = 0.1 + 0.4 * m.V(v, 0) / 3, a.UV(v, 1) = 0.1 + 0.2 * m.V(v, 1) / 3;
  EXPECT_NEAR(checkAtlas(a, 64, 64).stretch, std::sqrt(1.25), 1e-12);
}

TEST(AtlasCheck, LargeTextureIsFast) {
  // A 64 x 64 grid of quads filling the square checked at 4096^2.
  Mesh m = emptyMesh();
  int const n = 64;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      addQuad(m, double(i) / n, double(j) / n, double(i + 1) / n, double(j + 1) / n, 0.0);
  AtlasCheck c = checkAtlas(m, 4096, 4096, AtlasCheckOptions{2});
  EXPECT_EQ(c.charts, 1);  // neighbouring quads' corners have equal POSITION and UV: one chart
  EXPECT_NEAR(c.coverage, 1.0, 1e-12);
  EXPECT_EQ(c.overlapping_texels, 0);
  EXPECT_TRUE(c.valid());
}

}  // namespace
}  // namespace sigparam
