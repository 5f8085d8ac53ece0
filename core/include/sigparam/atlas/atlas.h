// The atlas stage (docs/ARCHITECTURE.md "Pipeline", stage 6): parameterize every chart, allocate texture area
// between charts by their scale-invariant energy, pack them and build the result mesh (seams as
// duplicated vertices, docs/FORMAT.md §2).
//
// Allocation: scaling chart c to UV area a_c changes its error as K_c / a_c^q (q = 2 for the linear
// metric, 1 for the constant one), so the total is smallest with a_c ∝ K_c^(1/(q+1)) — K_c^(1/3) for
// the linear metric, K_c^(1/2) for the constant metric, 3-D area for stretch (metric/energy.h
// allocationExponent). A floor `area_floor` of the texture area is shared in proportion to 3-D area
// so a chart whose signal is flat still gets texels for its own border and its neighbours' gutters.
#pragma once

#include <vector>

#include "sigparam/charts/chart.h"
#include "sigparam/mesh/mesh.h"
#include "sigparam/metric/energy.h"
#include "sigparam/metric/face_tensors.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct AtlasBuildOptions {
  Metric metric = Metric::kLinear;  // energy optimized and used for allocation; default linear
  double stretch_fraction = -1;     // λ of param/parameterize_chart.h; < 0 = defaultStretchFraction
  double area_floor = 0.05;         // share of the texture allocated by 3-D area; default 0.05
  int threads = 1;                  // charts optimized in parallel (util/parallel.h; 0 = all); the
                                    // result does not depend on it; default 1
};

struct ParameterizedChart {
  std::vector<int> faces;  // mesh faces of the chart, increasing
  ChartMesh chart;         // its welded standalone mesh
  MatrixX2d uv;            // #Vc by 2 optimized chart-local UVs (a valid embedding)
  double energy = 0;       // K_c: the metric's scale-invariant energy at uv
  double weight = 0;       // allocated share of the texture area (Σ = 1)
  int iterations = 0;      // optimizer iterations
};

struct ParameterizedCharts {
  std::vector<ParameterizedChart> charts;
  double stretch_fraction = 0;  // λ actually used
};

// Parameterizes every chart of `charts` (each must be a disk: see makeDisks) with the per-face
// tensors of `mesh`, `options.threads` charts at a time. Progress: stage "param", fraction = the
// share of the optimization done, charts weighted by their faces.
Result<ParameterizedCharts> parameterizeCharts(Mesh const& mesh, ChartSet const& charts,
                                               FaceTensors const& tensors,
                                               AtlasBuildOptions const& options,
                                               ProgressCallback const& progress = {});

// The allocation above: sets every chart's weight from its energy (pcs.charts[c].energy, K_c) and
// its faces' 3-D area (tensors.area), Σ weight = 1.
void allocateChartAreas(ParameterizedCharts& pcs, FaceTensors const& tensors, Metric metric, double area_floor);

// The charts with the UVs the mesh already has (mesh.UV, e.g. an artist's islands: --uv keep and
// --uv repack), not optimized: one chart vertex per mesh vertex of the chart (so an island that
// meets itself at a vertex keeps both UVs), uv = mesh.UV, energy K_c at those UVs
// (metric/energy.h scaleInvariantEnergy, over the faces whose UV area is above 1e-9 of the chart's:
// a degenerate UV triangle's infinite term would void it), and the weights of allocateChartAreas.
// The charts need not be disks. INVALID_ARGUMENT for a mesh without UVs, or, when `for_packing`
// (repack), a chart with no UV area (one to be kept as it is, --uv keep, just gets energy 0).
Result<ParameterizedCharts> chartsAsLaidOut(Mesh const& mesh, ChartSet const& charts, FaceTensors const& tensors,
                                            Metric metric, double area_floor = 0.05, bool for_packing = true);

struct AtlasResult {
  // The result mesh: the input's faces in the same order (face f of the result is face f of mesh),
  // one vertex per (chart, input vertex) pair with the input vertex's position and attributes, and
  // TEXCOORD_0 in [0,1]².
  Mesh mesh;
  std::vector<int> rotation;  // per chart: multiples of 90° applied by the packer
  double utilization = 0;     // chart area / texture area
};

// Packs the charts into a width×height texture with `gutter` texels between charts (PackOptions::
// gutter and bilinear_gutter), on `threads` threads (util/parallel.h; the result does not depend on
// it). Progress: stage "pack"; returning false cancels.
Result<AtlasResult> packAtlas(Mesh const& mesh, ParameterizedCharts const& charts, int width,
                              int height, int gutter, ProgressCallback const& progress = {},
                              int threads = 1, bool bilinear_gutter = false);

}  // namespace sigparam
