#include "sigparam/charts/segment.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <map>

#include "sigparam/mesh/mesh_io.h"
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
  ChartSet s = *segmentCharts(m, nullptr);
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
  ChartSet s = *segmentCharts(m, nullptr, o);
  // Three proxies at most before disk splitting; splitting may add a few.
  EXPECT_GE(s.count, 2);
  EXPECT_LE(s.count, 8);
  std::vector<int> w = weldByPosition(m);
  for (auto const& faces : chartFaceLists(s)) {
    EXPECT_TRUE(diskTopology(extractChart(m, w, faces)).isDisk());
  }
}

// The +z side of cube(n): a flat n×n square (the other sides' vertices stay, unused).
Mesh flatSquare(int n) {
  Mesh m = cube(n);
  std::vector<int> keep;
  for (int f = 0; f < m.numFaces(); ++f) {
    double z = (m.V(m.F(f, 0), 2) + m.V(m.F(f, 1), 2) + m.V(m.F(f, 2), 2)) / 3;
    if (z > 0.99) keep.push_back(f);
  }
  Mesh flat = m;
  flat.F.resize(keep.size(), 3);
  for (size_t k = 0; k < keep.size(); ++k) flat.F.row(k) = m.F.row(keep[k]);
  return flat;
}

TEST(Segment, FlatDiskStaysOneChart) { EXPECT_EQ(segmentCharts(flatSquare(3), nullptr)->count, 1); }

// Faces with two or three edge neighbours in one other chart.
int countNotchFaces(Mesh const& m, ChartSet const& s) {
  FaceAdjacency const adj = faceAdjacency(m);
  int count = 0;
  for (int f = 0; f < m.numFaces(); ++f) {
    std::map<int, int> other;
    for (int k = 0; k < 3; ++k) {
      int const g = adj.neighbour[f][k];
      if (g >= 0 && s.face_chart[g] != s.face_chart[f]) ++other[s.face_chart[g]];
    }
    for (auto const& [chart, n] : other) count += n >= 2;
  }
  return count;
}

// A flat square split into a left and a right chart; one face of the left chart at the border is
// given to the right chart, where it is a one-face bump with two edges on the left chart: a notch in
// the left chart. fillChartNotches gives it back and changes nothing else.
TEST(Segment, FillNotchesReturnsAOneFaceBumpToTheChartItNotches) {
  Mesh const flat = flatSquare(6);
  ChartSet halves;
  halves.count = 2;
  for (int f = 0; f < flat.numFaces(); ++f) {
    double x = (flat.V(flat.F(f, 0), 0) + flat.V(flat.F(f, 1), 0) + flat.V(flat.F(f, 2), 0)) / 3;
    halves.face_chart.push_back(x < 0 ? 0 : 1);
  }
  ASSERT_EQ(countNotchFaces(flat, halves), 0);
  EXPECT_EQ(fillChartNotches(flat, halves).face_chart, halves.face_chart);  // nothing to do
  FaceAdjacency const adj = faceAdjacency(flat);
  std::vector<int> const weld = weldByPosition(flat);
  int bump = -1;
  for (int f = 0; f < flat.numFaces() && bump < 0; ++f) {
    if (halves.face_chart[f] != 0) continue;
    int left = 0, right = 0;
    for (int k = 0; k < 3; ++k) {
      int const g = adj.neighbour[f][k];
      if (g >= 0) (halves.face_chart[g] == 0 ? left : right) += 1;
    }
    if (left != 2 || right != 1) continue;
    ChartSet moved = halves;
    moved.face_chart[f] = 1;
    std::vector<std::vector<int>> lists = chartFaceLists(moved);
    if (diskTopology(extractChart(flat, weld, lists[0])).isDisk() &&
        diskTopology(extractChart(flat, weld, lists[1])).isDisk()) {
      bump = f;
    }
  }
  ASSERT_GE(bump, 0);
  ChartSet notched = halves;
  notched.face_chart[bump] = 1;
  EXPECT_EQ(countNotchFaces(flat, notched), 1);
  ChartSet const filled = fillChartNotches(flat, notched);
  EXPECT_EQ(filled.count, 2);
  EXPECT_EQ(filled.face_chart, halves.face_chart);
}

// On a real scan the unfilled automatic charts have dozens of one-face notches; filling removes them.
TEST(Segment, AutomaticChartsOfTheMushroomLoseTheirOneFaceNotches) {
  Result<LoadedMesh> lm = loadMeshFile(std::string(SIGPARAM_TEST_DATA_DIR) + "/mushroom-low.glb");
  ASSERT_TRUE(lm.isOk()) << lm.status().toString();
  SegmentOptions o;
  o.fill_notches = false;
  ChartSet const raw = *segmentCharts(lm->mesh, nullptr, o);
  o.fill_notches = true;
  ChartSet const filled = *segmentCharts(lm->mesh, nullptr, o);
  int const before = countNotchFaces(lm->mesh, raw), after = countNotchFaces(lm->mesh, filled);
  std::printf("notch faces: %d without filling, %d with\n", before, after);
  EXPECT_GT(before, 0);
  EXPECT_EQ(after, 0);
  std::vector<int> const w = weldByPosition(lm->mesh);
  for (auto const& faces : chartFaceLists(filled)) {
    EXPECT_TRUE(diskTopology(extractChart(lm->mesh, w, faces)).isDisk());
  }
}

}  // namespace
}  // namespace sigparam
