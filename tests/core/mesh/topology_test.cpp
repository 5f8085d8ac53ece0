#include "sigparam/mesh/topology.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <tuple>

namespace sigparam {
namespace {

// Two triangles of a unit square, the shared edge's vertices duplicated (a seam).
Mesh seamSquare() {
  Mesh m;
  m.V.resize(6, 3);
  m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0,  // face 0
      0, 0, 0, 1, 1, 0, 0, 1, -0.0;   // face 1 (copies of 0 and 2; -0.0 welds with 0.0)
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 3, 4, 5;
  return m;
}

TEST(Topology, WeldsBitIdenticalPositionsIncludingSignedZero) {
  Mesh m = seamSquare();
  m.V(5, 2) = -0.0;
  std::vector<int> w = weldByPosition(m);
  EXPECT_EQ(w[3], 0);
  EXPECT_EQ(w[4], 2);
  EXPECT_EQ(w[5], 5);
}

TEST(Topology, AdjacencyAcrossWeldedSeamAndUvSeam) {
  Mesh m = seamSquare();
  FaceAdjacency adj = faceAdjacency(m);
  EXPECT_EQ(adj.neighbour[0][1], 1);  // edge (2,0) of face 0 is opposite corner 1
  EXPECT_EQ(adj.neighbour[1][2], 0);  // edge (3,4) of face 1 is opposite corner 2
  EXPECT_EQ(adj.boundary_edges, 4);
  int count = 0;
  faceComponents(adj, &count);
  EXPECT_EQ(count, 1);

  // Different UVs on the two copies: a UV seam separates the faces into two islands.
  m.UV.resize(6, 2);
  m.UV << 0, 0, 0.5, 0, 0.5, 0.5, 0.6, 0, 0.9, 0.5, 0.6, 0.5;
  FaceAdjacency uv = faceAdjacency(m, {}, true);
  EXPECT_EQ(uv.neighbour[0][1], -1);
  faceComponents(uv, &count);
  EXPECT_EQ(count, 2);
}

TEST(Topology, CountsNonManifoldEdges) {
  Mesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  m.F.resize(3, 3);
  m.F << 0, 1, 2, 1, 0, 3, 0, 1, 4;  // edge (0,1) shared by three faces
  FaceAdjacency adj = faceAdjacency(m);
  EXPECT_EQ(adj.non_manifold_edges, 1);
  EXPECT_EQ(adj.neighbour[0][2], -1);
}

// sortedEdgeSides against a comparison sort of the same sides by (key, face, corner): random faces
// over few vertices (repeated and degenerate faces, many sides per edge), a fan of 200 faces around
// one vertex (a bucket beyond the insertion sort's), and representatives far beyond the vertex count.
TEST(Topology, SortedEdgeSidesAreInKeyFaceCornerOrder) {
  auto reference = [](Mesh const& m, std::vector<int> const& weld) {
    std::vector<EdgeSide> he;
    for (int f = 0; f < m.numFaces(); ++f)
      for (int i = 0; i < 3; ++i) {
        uint32_t a = static_cast<uint32_t>(weld[m.F(f, (i + 1) % 3)]), b = static_cast<uint32_t>(weld[m.F(f, (i + 2) % 3)]);
        if (a > b) std::swap(a, b);
        he.push_back({(static_cast<uint64_t>(a) << 32) | b, f, i});
      }
    std::sort(he.begin(), he.end(), [](EdgeSide const& l, EdgeSide const& r) {
      return l.key != r.key ? l.key < r.key : (l.face != r.face ? l.face < r.face : l.corner < r.corner);
    });
    return he;
  };
  auto expectSame = [](std::vector<EdgeSide> const& got, std::vector<EdgeSide> const& want) {
    ASSERT_EQ(got.size(), want.size());
    for (size_t k = 0; k < got.size(); ++k) {
      ASSERT_EQ(got[k].key, want[k].key) << k;
      ASSERT_EQ(got[k].face, want[k].face) << k;
      ASSERT_EQ(got[k].corner, want[k].corner) << k;
    }
  };
  std::mt19937 rng(7);
  Mesh m;
  int const nv = 40, nf = 600;
  m.V.setZero(nv, 3);
  m.F.resize(nf, 3);
  std::uniform_int_distribution<int> vertex(0, nv - 1);
  for (int f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c) m.F(f, c) = f < 200 && c == 0 ? 0 : vertex(rng);  // faces 0..199: a fan at 0
  std::vector<int> identity(nv);
  for (int v = 0; v < nv; ++v) identity[v] = v;
  std::vector<EdgeSide> const got = sortedEdgeSides(m, identity);
  expectSame(got, reference(m, identity));
  // Few buckets hold many sides (the fan's and the random ones'), or the test would not reach the
  // merge sort.
  EXPECT_GT(std::count_if(got.begin(), got.end(), [](EdgeSide const& e) { return (e.key >> 32) == 0; }), 32);
  std::vector<int> sparse(nv);
  for (int v = 0; v < nv; ++v) sparse[v] = v * 1000003 % 2000000000;  // beyond 4 × the sides
  expectSame(sortedEdgeSides(m, sparse), reference(m, sparse));
}

// weldByPosition against a map from position bits to the first index: 20,000 vertices on a grid of
// float32 coordinates (whose doubles end in 29 zero bits, the case a table indexed by the hash's
// low bits would crowd), each of 1,331 positions about 15 times in random order, signed zeros
// among them.
TEST(Topology, WeldMatchesAMapFromPositionToItsFirstIndex) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> cell(-5, 5);  // 1,331 positions
  int const n = 20000;
  Mesh m;
  m.V.resize(n, 3);
  for (int v = 0; v < n; ++v)
    for (int c = 0; c < 3; ++c) m.V(v, c) = static_cast<double>(static_cast<float>(cell(rng) * 0.1f));
  m.V(1, 0) = -0.0;
  m.V(2, 0) = 0.0;
  std::map<std::tuple<uint64_t, uint64_t, uint64_t>, int> first;
  std::vector<int> const w = weldByPosition(m);
  ASSERT_EQ(static_cast<int>(w.size()), n);
  int merged = 0;
  for (int v = 0; v < n; ++v) {
    PositionKey const k = positionKey(m.V(v, 0), m.V(v, 1), m.V(v, 2));
    auto const it = first.emplace(std::make_tuple(k.x, k.y, k.z), v).first;
    ASSERT_EQ(w[v], it->second) << v;
    merged += w[v] != v;
  }
  EXPECT_GT(merged, n / 2);  // most vertices weld onto an earlier one
}

}  // namespace
}  // namespace sigparam
