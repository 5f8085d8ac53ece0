#include "sigparam/charts/segment.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <map>

#include "sigparam/mesh/topology.h"

namespace sigparam {
namespace {

// Closed cube [-1,1]^3, each side an n×n grid (vertices shared along the cube's edges by position).
Mesh cube(int n) {
  Mesh m;
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      int base = static_cast<int>(v.size());
      int u = (axis + 1) % 3, w = (axis + 2) % 3;
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
          Eigen::Vector3d p;
          p[axis] = sign;
          p[u] = -1 + 2.0 * i / n;
          p[w] = -1 + 2.0 * j / n;
          v.push_back(p);
        }
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          int a = base + j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
          if (sign > 0) {
            f.push_back({a, b, d});
            f.push_back({a, d, c});
          } else {
            f.push_back({a, d, b});
            f.push_back({a, c, d});
          }
        }
    }
  }
  m.V.resize(v.size(), 3);
  for (size_t i = 0; i < v.size(); ++i) m.V.row(i) = v[i].transpose();
  m.F.resize(f.size(), 3);
  for (size_t i = 0; i < f.size(); ++i) m.F.row(i) = f[i].transpose();
  return m;
}

TEST(Segment, CubeSplitsAlongItsCreasesIntoSixPlanarDisks) {
  Mesh m = cube(6);
  ChartSet s = segmentCharts(m, nullptr);
  EXPECT_EQ(s.count, 6);
  std::vector<int> w = weldByPosition(m);
  for (auto const& faces : chartFaceLists(s)) {
    EXPECT_TRUE(diskTopology(extractChart(m, w, faces)).isDisk());
    // Every face of a chart has the same normal (one side of the cube).
    Eigen::Vector3d n0;
    for (size_t k = 0; k < faces.size(); ++k) {
      int f = faces[k];
      Eigen::Vector3d n = (m.V.row(m.F(f, 1)) - m.V.row(m.F(f, 0)))
                              .transpose()
                              .cross((m.V.row(m.F(f, 2)) - m.V.row(m.F(f, 0))).transpose())
                              .normalized();
      if (k == 0) n0 = n;
      EXPECT_GT(n.dot(n0), 0.999);
    }
  }
}

TEST(Segment, RespectsTheChartBound) {
  Mesh m = cube(4);
  SegmentOptions o;
  o.max_charts = 3;
  o.min_chart_faces = 1;
  ChartSet s = segmentCharts(m, nullptr, o);
  // Three proxies at most before disk splitting; splitting may add a few.
  EXPECT_GE(s.count, 2);
  EXPECT_LE(s.count, 8);
  std::vector<int> w = weldByPosition(m);
  for (auto const& faces : chartFaceLists(s)) {
    EXPECT_TRUE(diskTopology(extractChart(m, w, faces)).isDisk());
  }
}

TEST(Segment, FlatDiskStaysOneChart) {
  Mesh m = cube(3);
  // Keep only the +z side: a flat square.
  std::vector<int> keep;
  for (int f = 0; f < m.numFaces(); ++f) {
    double z = (m.V(m.F(f, 0), 2) + m.V(m.F(f, 1), 2) + m.V(m.F(f, 2), 2)) / 3;
    if (z > 0.99) keep.push_back(f);
  }
  Mesh flat = m;
  flat.F.resize(keep.size(), 3);
  for (size_t k = 0; k < keep.size(); ++k) flat.F.row(k) = m.F.row(keep[k]);
  EXPECT_EQ(segmentCharts(flat, nullptr).count, 1);
}

}  // namespace
}  // namespace sigparam
