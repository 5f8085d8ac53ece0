// Internal: a bounding-volume hierarchy over a mesh's non-degenerate triangles answering the two
// queries of normal shooting (docs/FORMAT.md §5): the intersection of a line p + t·d nearest to p
// within |t| <= t_max, and the closest point of the surface. Binned-SAH build (Wald 2007, "On fast
// construction of SAH-based bounding volume hierarchies"); line-triangle test after Möller & Trumbore
// 1997 ("Fast, minimum storage ray-triangle intersection"), closest point on a triangle after Ericson
// 2005 (Real-Time Collision Detection §5.1.5). Queries are const and thread-safe.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sigparam/mesh/mesh.h"

namespace sigparam::detail {

struct TriangleHit {
  int face = -1;         // original face index in the mesh given to build()
  double b0 = 0, b1 = 0, b2 = 0;  // barycentric coordinates of the point in that face (sum 1, >= 0)
  double t = 0;          // line parameter (line query) or squared distance (closest-point query)
};

class TriangleBvh {
 public:
  // Faces whose (b − a) × (c − a) is zero or non-finite are left out (degenerate). threads: as
  // parallelFor's; the hierarchy does not depend on them.
  void build(MatrixX3d const& V, MatrixX3i const& F, int threads = 1);

  int numTriangles() const { return static_cast<int>(tris_.size()); }

  // Over all triangles, the intersection of the line p + t·d (d unit length) with the smallest |t|
  // among |t| <= t_max; on a tie in |t| the positive t wins. False when there is none.
  bool nearestLineHit(Eigen::Vector3d const& p, Eigen::Vector3d const& d, double t_max,
                      TriangleHit* hit) const;

  // The closest point of the triangles to p (hit->t = squared distance). False only when empty.
  bool closestPoint(Eigen::Vector3d const& p, TriangleHit* hit) const;

 private:
  struct Tri {
    double v0[3], e1[3], e2[3];
    int face;
  };
  struct Node {
    double lo[3], hi[3];
    int32_t first;  // leaf: first triangle; inner: index of the left child (right = left + 1)
    int32_t count;  // leaf: number of triangles (> 0); inner: 0
  };
  std::vector<Tri> tris_;
  std::vector<Node> nodes_;
};

}  // namespace sigparam::detail
