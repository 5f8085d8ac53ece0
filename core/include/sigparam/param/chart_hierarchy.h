// The multiresolution hierarchy of one chart (paper §5, after Sander, Gortler, Snyder, Hoppe 2002,
// "Signal-Specialized Parametrization", and Hoppe 1996, "Progressive Meshes"):
//
// - buildChartHierarchy: a progressive mesh of the chart made by half-edge collapses in texture space
//   (shortest UV edge first), each collapse keeping the chart a disk (link condition), every
//   texture triangle around it counter-clockwise and not much thinner than before, and, on the
//   outline, the new boundary edge clear of every other one. Snapshots of the sequence at 1/ratio of
//   the previous vertex count are the levels; a vertex of a coarse level keeps its texture position,
//   so every level is an embedding at the UVs it was built from (parameterizeChart checks, and
//   optimizes the chart flat when one is not).
// - restrictProblem (fine to coarse): each fine face's tensors (H̃ or the IMT, and the geometric
//   stretch as an IMT: area·JᵀJ) expressed in texture space at those UVs by the affine rule and added
//   to the coarse face that holds the fine face's centroid, then expressed in that coarse face's frame
//   (a coarse face that holds no centroid shares the stretch of its neighbour with the most). The
//   coarse chart's per-face sums of each term equal the fine chart's at the UVs it was built from
//   and under any affine map of them.
// - prolongate (coarse to fine): the vertices a level adds over the next coarser one keep their
//   barycentric coordinates in the coarse face that held them at those UVs.
//
// parameterizeChart (parameterize_chart.h) uses them for charts of ParamOptions::hierarchy_min_faces
// faces and more: it optimizes the coarsest level first and each finer level from the coarser's
// solution. Deterministic: no threads, fixed orders.
#pragma once

#include <functional>
#include <vector>

#include "sigparam/param/chart_problem.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct HierarchyOptions {
  double ratio = 4;           // vertices of a level / vertices of the next coarser one; default 4
  // No level has fewer vertices: the coarsest has between this and ratio times as many. Default 300.
  int coarsest_vertices = 300;
  // A collapse may not leave a texture triangle of quality 4√3·area / Σ edge² below this, unless
  // it was already lower before (then it may not get lower). Default 0.2.
  double min_quality = 0.2;
  // A boundary vertex may collapse along the boundary only where its distance to the new boundary
  // edge is at most this fraction of that edge's length (the outline keeps its shape). Default 0.1.
  double boundary_flatness = 0.1;
};

struct ChartLevel {
  MatrixX3i F;              // faces on this level's vertices 0..#vertex-1, counter-clockwise at the UVs
  std::vector<int> vertex;  // level vertex -> chart vertex; each level's set contains the next coarser's
  // Per vertex, where it sits in the next coarser level at the UVs (empty on the coarsest level): its
  // index there, or -1 and the coarse face that holds it (the nearest when none does, at the
  // outline's collapses) with its barycentric coordinates, clamped to that face.
  std::vector<int> coarse_vertex;
  std::vector<int> coarse_face;
  std::vector<Eigen::Vector3d> coarse_bary;
};

struct ChartHierarchy {
  // levels[0] is the chart itself (F as given, every vertex); levels[k] for k >= 1 are coarser.
  std::vector<ChartLevel> levels;
};

// The rows of uv (#V by 2, the chart's) at a level's vertices.
MatrixX2d levelUv(MatrixX2d const& uv, ChartLevel const& level);

// Only the chart itself when it cannot be coarsened by at least √ratio. uv must be a valid embedding
// of F (#V by 2) and F a disk (else checkDiskTopology's error). O(#F log #F). keep_going (may be empty) is asked before each level's
// first candidate collapse and after every 4096 candidates; kCancelled when it returns false.
Result<ChartHierarchy> buildChartHierarchy(MatrixX3i const& F, MatrixX2d const& uv,
                                           HierarchyOptions const& options = {},
                                           std::function<bool()> const& keep_going = {});

// The coarse level's chart problem, as described above: V the kept vertices' 3-D positions; X and area
// encode the redistributed stretch IMT S (area·XᵀX = S in the coarse face's texture edge basis, so
// area = (det S / 4)^(1/4) and det X = 2·area); htilde and imt as the problem has them.
ChartProblem restrictProblem(ChartProblem const& fine, MatrixX2d const& uv, ChartLevel const& coarse);

// Coarse to fine: level k-1's vertex positions (#levels[k-1].vertex by 2) from level k's (k >= 1).
// The kept vertices keep theirs, the others their barycentric coordinates in the coarse face that held
// them, so the fine level inherits the coarse map piecewise affinely; then the vertices of triangles
// this flips (across a coarse edge where the map bends) move to the centroid of their 1-ring's kernel,
// for up to 8 passes. The result can still have flipped triangles when a ring has no kernel.
MatrixX2d prolongate(ChartHierarchy const& hierarchy, int k, MatrixX2d const& coarse_uv);

}  // namespace sigparam
