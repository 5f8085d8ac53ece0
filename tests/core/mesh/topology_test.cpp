#include "sigparam/mesh/topology.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace sigparam
