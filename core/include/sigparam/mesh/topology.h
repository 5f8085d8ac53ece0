// Topology of a triangle mesh computed on its position-welded version (docs/FORMAT.md §1):
// vertices with bit-identical positions (-0.0 == +0.0) are the same surface point.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sigparam/mesh/mesh.h"

namespace sigparam {

// The bit pattern of v with -0.0 taken as +0.0: bit-identical values (docs/FORMAT.md §1, §2) compare equal.
uint64_t weldBits(double v);

// The identity of a position for welding: the bit patterns of x, y, z with -0.0 taken as +0.0.
struct PositionKey {
  uint64_t x, y, z;
  bool operator==(PositionKey const& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct PositionKeyHash {
  size_t operator()(PositionKey const& k) const;
};
PositionKey positionKey(double x, double y, double z);

// Per vertex: the index of its welded representative (smallest original index with that position).
std::vector<int> weldByPosition(Mesh const& mesh);

// One side of an edge of the welded mesh: the edge of `face` opposite corner `corner`, keyed by its
// welded vertex pair (min << 32 | max).
struct EdgeSide {
  uint64_t key;
  int face;
  int corner;
};

// Every face's three edge sides (3·#F), sorted by (key, face, corner): the sides of one edge are
// consecutive, in face order. `weld` is weldByPosition(mesh) or another per-vertex representative.
std::vector<EdgeSide> sortedEdgeSides(Mesh const& mesh, std::vector<int> const& weld);

// Face-to-face adjacency across edges on the welded mesh.
struct FaceAdjacency {
  // neighbour[f][i]: face across the edge opposite corner i (edge (i+1, i+2)), or -1 on a border
  // or on a non-manifold edge (more than two faces).
  std::vector<std::array<int, 3>> neighbour;
  // neighbour_edge[f][i]: index j of that edge inside the neighbour (its corner opposite), or -1.
  std::vector<std::array<int, 3>> neighbour_edge;
  int non_manifold_edges = 0;   // edges with more than two incident faces
  int boundary_edges = 0;       // edges with exactly one incident face
};

// weld may be empty, in which case weldByPosition(mesh) is used.
// If uv_seams is true, two faces are only adjacent when they also share the UV vertices of the edge
// (an edge that is a UV seam counts as a border): this gives UV-island adjacency.
FaceAdjacency faceAdjacency(Mesh const& mesh, std::vector<int> const& weld = {},
                            bool uv_seams = false);

// Connected components of faces under adj. Returns #F labels in 0..count-1 (ordered by first face).
std::vector<int> faceComponents(FaceAdjacency const& adj, int* count = nullptr);

}  // namespace sigparam
