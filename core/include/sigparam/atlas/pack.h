// Atlas packing: places parameterized charts into a W×H texture with a gutter, each chart scaled to its
// allocated share of the texture area and rotated by a multiple of 90° (which leaves the three metrics'
// energies unchanged: docs/ARCHITECTURE.md "The metric", on orientation).
//
// Algorithm (rasterized first-fit packing): every chart is conservatively rasterized at texel
// resolution into the texels it occupies — its footprint (a texel whose square meets a triangle)
// dilated by the gutter g, or with bilinear_gutter and g >= 2 the texels that bilinear lookups inside
// it read (a texel whose square, widened by half a texel on each side, meets a triangle) dilated by
// g − 2 — and charts are placed in decreasing order of allocated area, each at
// the first position (lowest row, then leftmost column) and rotation where its dilated footprint meets
// no texel of the charts already placed (a bitmap of the texture, 64 texels per word; a blocked
// candidate jumps past the blocking run), so small charts fill the holes between large ones. The
// global scale is the largest one (bisection) at which every chart fits into W×H.
#pragma once

#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct PackChart {
  MatrixX2d uv;  // #Vc by 2 chart-local UVs (any scale, any position)
  MatrixX3i F;   // #Fc by 3 chart-local triangles
  double weight = 1;  // share of the texture area this chart should get (any positive scale)
};

struct PackOptions {
  int width = 512;            // texture width in texels
  int height = 512;           // texture height in texels
  int gutter = 2;             // minimum number of empty texels between two charts' footprints
  bool bilinear_gutter = false;  // with gutter g >= 2: keep apart what bilinear lookups read
                              // instead (no texel read in two charts, g − 2 texels between)
  bool allow_rotation = true; // try rotations by 90°, 180°, 270°
  int search_steps = 10;      // bisection steps on the global scale (10: within 0.1% of the best)
  int threads = 1;            // worker threads (util/parallel.h; 0 = all); the result does not
                              // depend on it; default 1
};

struct PackPlacement {
  double scale = 1;   // texel units per chart-local UV unit
  int rotation = 0;   // multiples of 90°, counter-clockwise in (u, v)
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();  // texel offset after scaling and rotation
};

struct PackResult {
  std::vector<MatrixX2d> uv;             // per chart: atlas UVs in [0,1]², same rows as the input
  std::vector<PackPlacement> placement;  // per chart
  double utilization = 0;  // Σ chart UV area / texture area (in texel units)
  int used_height = 0;     // rows of the texture reached by the lowest chart
};

// Precondition: every chart has at least one triangle with positive UV area; weights > 0.
// Fails (RESOURCE_EXHAUSTED) only if not even a tiny scale fits (more charts than texels).
// Progress: stage "pack", at least every 50 ms (per chart placed); returning false cancels
// (CANCELLED) within one chart's placement.
Result<PackResult> packCharts(std::vector<PackChart> const& charts, PackOptions const& options,
                              ProgressCallback const& progress = {});

}  // namespace sigparam
