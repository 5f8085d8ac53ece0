// Charts: a partition of a mesh's faces into pieces that are each parameterized on their own.
// Every chart handed to the parameterizer must be a topological disk (one component, one boundary
// loop, Euler characteristic 1); makeDisks() splits charts until that holds.
#pragma once

#include <string>
#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/mesh/topology.h"
#include "sigparam/util/status.h"

namespace sigparam {

// A partition of the faces: face_chart[f] in 0..count-1.
struct ChartSet {
  std::vector<int> face_chart;  // #F
  int count = 0;
};

// The faces of each chart, each list in increasing face order.
std::vector<std::vector<int>> chartFaceLists(ChartSet const& charts);

// One chart as a standalone mesh on the position-welded vertices of its faces.
struct ChartMesh {
  MatrixX3d V;                     // #Vc by 3 positions
  MatrixX3i F;                     // #Fc by 3 chart-local vertex indices, same corner order as the mesh
  std::vector<int> faces;          // #Fc: chart face -> mesh face
  std::vector<int> vertex_source;  // #Vc: chart vertex -> a mesh vertex with that position
};

// weld: weldByPosition(mesh). faces: the chart's mesh faces (any order; kept in that order).
ChartMesh extractChart(Mesh const& mesh, std::vector<int> const& weld, std::vector<int> const& faces);

struct DiskTopology {
  int components = 0;
  int boundary_loops = 0;
  int euler = 0;  // V - E + F
  bool isDisk() const { return components == 1 && boundary_loops == 1 && euler == 1; }
};
DiskTopology diskTopology(ChartMesh const& chart);

// Sources of charts (docs/ARCHITECTURE.md "Pipeline", stage 3).
ChartSet chartsFromComponents(Mesh const& mesh);
// UV islands of the input TEXCOORD_0: faces adjacent across an edge whose UVs agree.
Result<ChartSet> chartsFromUvIslands(Mesh const& mesh);
// A per-vertex attribute (first component, rounded to an integer); a face belongs to the chart of its
// corners when they agree, else to the value of its first corner.
Result<ChartSet> chartsFromAttribute(Mesh const& mesh, std::string const& name);

// Splits every chart that is not a topological disk into pieces that are (repeated two-seed region
// growing from the two faces farthest apart inside the chart). Charts that are disks are unchanged.
// Returns the new partition with charts renumbered in order of their first face.
ChartSet makeDisks(Mesh const& mesh, ChartSet const& charts);

// The disks of one chart's faces, split as makeDisks splits a chart: the chart itself when it is
// a disk. weld = weldByPosition(mesh), adj = faceAdjacency(mesh, weld). Cost proportional to the
// chart (plus one #F scratch array), so that callers splitting many small parts stay linear.
std::vector<std::vector<int>> splitIntoDisks(Mesh const& mesh, std::vector<int> const& weld,
                                             FaceAdjacency const& adj, std::vector<int> faces);

// Renumbers chart ids in order of first appearance and drops empty ones.
ChartSet compactCharts(std::vector<int> face_chart);

}  // namespace sigparam
