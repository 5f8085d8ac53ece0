// Disk topology checks, the initial bijective embedding and the embedding validity check.
//
// Initial embedding: Floater 2003, "Mean value coordinates" (Tutte's barycentric mapping theorem with
// positive mean-value weights): boundary fixed on a circle by arc length, interior vertices solve a
// sparse linear system; for a convex boundary every triangle is positively oriented (Floater 1997/2003).
#pragma once

#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/util/status.h"

namespace sigparam {

// All boundary loops of the triangle set F over #V = num_vertices vertices, each a list of vertex
// indices in the direction of the boundary half-edges (the faces lie to the left). Loops are ordered by
// their smallest half-edge (deterministic). Fails on non-manifold edges or inconsistent orientation.
Result<std::vector<std::vector<int>>> boundaryLoops(MatrixX3i const& F, int num_vertices);

// Checks that F is a topological disk: every vertex used, edge- and vertex-manifold, consistently
// oriented, connected, exactly one boundary loop, Euler characteristic V − E + F = 1.
// Returns the boundary loop (faces to its left) or kInvalidArgument naming the failed condition.
Result<std::vector<int>> checkDiskTopology(MatrixX3i const& F, int num_vertices);

// Floater mean-value (Tutte) embedding of a disk: boundary on the unit circle counter-clockwise by 3-D
// arc length, interior vertices from the mean-value weights of the 3-D positions V (#V by 3).
// Returns #V by 2 UVs with all faces counter-clockwise, or an error if the topology is not a disk or
// the linear solve fails.
Result<MatrixX2d> tutteEmbedding(MatrixX3i const& F, MatrixX3d const& V);

// Validity of a chart's UVs as an embedding.
struct EmbeddingCheck {
  bool valid = false;
  int non_positive_faces = 0;        // faces with det U <= min_relative_area · mean |det U| (or NaN)
  int boundary_intersections = 0;    // pairs of boundary edges that intersect (or adjacent ones that
                                     // fold back onto each other)
};

// Clearance between the boundary's distant parts: the smallest, over pairs of boundary edges that
// share no vertex, of max(d_uv·s / (fraction·sqrt(A)), 4·d_uv·l / d_3d), capped at 1 — d_uv and d_3d the
// distances between the two edges in UV and in 3-D, A the chart's 3-D area, s = sqrt(A / UV area)
// the chart's UV-to-3-D scale and l the two edges' own scale (their 3-D length over their UV
// length). Below 1, two stretches of boundary have come closer in the texture than fraction·sqrt(A) of the chart while
// they are more than 4 times farther apart on the surface than their own scale explains: a pinch,
// where bilinear filtering mixes the texels of distant surface points. A region the map merely
// compresses does not count, unless the compression is so anisotropic that an edge along it and one
// across it (at a corner of a strip squeezed 10:1 across) disagree on the scale by 4x. Invariant to
// a uniform scale of the UVs.
// V: #V by 3 positions of the chart; F its faces (for the areas). Returns 1 when fraction <= 0, the UV
// area is not positive, or the boundary has fewer than 4 edges. O(B log B + k) (sweep over x).
// below (optional): filled with the vertices of the pairs whose value is below `floor` (each pair's
// four endpoints; unsorted, may repeat). frame (optional): the chart's 3-D area and the UV-to-3-D
// scale s to use instead of computing them from F, V and uv (see clearanceFrame) — an optimizer
// compares trial steps against the scale of its accepted state, so that growing the chart does not
// count as closing a gap.
struct ClearanceFrame {
  double area3d = 0;  // Σ 3-D triangle areas
  double scale = 0;   // sqrt(area3d / UV area); 0 when the UV area is not positive
};
ClearanceFrame clearanceFrame(MatrixX3i const& F, MatrixX3d const& V, MatrixX2d const& uv);
double boundaryClearance(MatrixX3i const& F, MatrixX3d const& V, MatrixX2d const& uv,
                         std::vector<int> const& boundary, double fraction,
                         std::vector<int>* below = nullptr, double floor = 1.0,
                         ClearanceFrame const* frame = nullptr);

// uv is #V by 2; boundary is the loop from checkDiskTopology. With all faces positively oriented and a
// simple boundary curve the map is a bijection onto the region the boundary encloses (degree argument).
EmbeddingCheck checkEmbedding(MatrixX3i const& F, MatrixX2d const& uv, std::vector<int> const& boundary,
                              double min_relative_area = 1e-12);

// Number of intersecting pairs of boundary edges (sort-and-sweep over x intervals; O(B log B + k)).
// Stops counting at max_count. Adjacent edges count only if they overlap collinearly.
int countBoundaryIntersections(MatrixX2d const& uv, std::vector<int> const& boundary,
                               int max_count = 1 << 30);

}  // namespace sigparam
