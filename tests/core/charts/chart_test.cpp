#include "sigparam/charts/chart.h"

#include <gtest/gtest.h>

#include "sigparam/mesh/topology.h"

namespace sigparam {
namespace {

// n×n grid of the unit square, two triangles per cell.
Mesh grid(int n) {
  Mesh m;
  m.V.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.V.row(j * (n + 1) + i) << double(i) / n, double(j) / n, 0;
  m.F.resize(2 * n * n, 3);
  int f = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

// Closed octahedron subdivided? A plain octahedron is enough: 8 faces, sphere topology.
Mesh octahedron() {
  Mesh m;
  m.V.resize(6, 3);
  m.V << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  m.F.resize(8, 3);
  m.F << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
  return m;
}

std::vector<int> allFaces(Mesh const& m) {
  std::vector<int> f(m.numFaces());
  for (int i = 0; i < m.numFaces(); ++i) f[i] = i;
  return f;
}

TEST(Charts, GridIsADisk) {
  Mesh m = grid(4);
  ChartMesh c = extractChart(m, weldByPosition(m), allFaces(m));
  DiskTopology t = diskTopology(c);
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.boundary_loops, 1);
  EXPECT_EQ(t.euler, 1);
  EXPECT_TRUE(t.isDisk());
  EXPECT_EQ(c.V.rows(), 25);
}

TEST(Charts, ClosedSurfaceIsNotADiskAndIsSplitIntoDisks) {
  Mesh m = octahedron();
  ChartSet one = chartsFromComponents(m);
  EXPECT_EQ(one.count, 1);
  std::vector<int> w = weldByPosition(m);
  EXPECT_FALSE(diskTopology(extractChart(m, w, allFaces(m))).isDisk());
  ChartSet disks = makeDisks(m, one);
  EXPECT_GE(disks.count, 2);
  for (auto const& faces : chartFaceLists(disks)) {
    EXPECT_TRUE(diskTopology(extractChart(m, w, faces)).isDisk());
  }
}

TEST(Charts, AnnulusIsSplitIntoDisks) {
  Mesh m = grid(6);
  // Remove the 2x2 cells in the middle: an annulus (two boundary loops).
  std::vector<int> keep;
  for (int f = 0; f < m.numFaces(); ++f) {
    int cell = f / 2, i = cell % 6, j = cell / 6;
    if (!(i >= 2 && i <= 3 && j >= 2 && j <= 3)) keep.push_back(f);
  }
  Mesh a = m;
  a.F.resize(keep.size(), 3);
  for (size_t k = 0; k < keep.size(); ++k) a.F.row(k) = m.F.row(keep[k]);
  std::vector<int> w = weldByPosition(a);
  DiskTopology t = diskTopology(extractChart(a, w, allFaces(a)));
  EXPECT_EQ(t.boundary_loops, 2);
  EXPECT_FALSE(t.isDisk());
  ChartSet disks = makeDisks(a, chartsFromComponents(a));
  EXPECT_GE(disks.count, 2);
  for (auto const& faces : chartFaceLists(disks)) {
    EXPECT_TRUE(diskTopology(extractChart(a, w, faces)).isDisk());
  }
}

TEST(Charts, PinchedVertexIsNotADisk) {
  // Two triangles touching at one vertex only.
  Mesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 3, 4;
  DiskTopology t = diskTopology(extractChart(m, weldByPosition(m), allFaces(m)));
  EXPECT_FALSE(t.isDisk());
}

TEST(Charts, FromAttributeAndUvIslands) {
  Mesh m = grid(2);
  Eigen::MatrixXd chart(m.numVertices(), 1);
  for (int v = 0; v < m.numVertices(); ++v) chart(v, 0) = m.V(v, 0) < 0.5 ? 0 : 1;
  m.attributes["_CHART"] = chart;
  Result<ChartSet> s = chartsFromAttribute(m, "_CHART");
  ASSERT_TRUE(s.isOk());
  EXPECT_EQ(s->count, 2);
  EXPECT_FALSE(chartsFromAttribute(m, "_NOPE").isOk());
  EXPECT_FALSE(chartsFromUvIslands(m).isOk());  // no TEXCOORD_0
  m.UV = m.V.leftCols(2);
  Result<ChartSet> uv = chartsFromUvIslands(m);
  ASSERT_TRUE(uv.isOk());
  EXPECT_EQ(uv->count, 1);
}

}  // namespace
}  // namespace sigparam
