// Validity and quality of a texture atlas (docs/FORMAT.md §2 "Results" and §6): out-of-range and
// non-finite coordinates, charts, flipped triangles, overlapping texels, coverage, L2 stretch
// (Sander, Snyder, Gortler, Hoppe 2001, "Texture Mapping Progressive Meshes") and utilization.
#pragma once

#include <cstdint>
#include <functional>

#include "sigparam/mesh/mesh.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct AtlasCheckOptions {
  int threads =
      1;  // worker threads for the texel tests; the result does not depend on it; default 1
};

struct AtlasCheck {
  bool has_uv = false;           // mesh carries TEXCOORD_0 (otherwise everything else is 0)
  int64_t out_of_range_uvs = 0;  // referenced vertices with a finite UV outside [-1e-6, 1 + 1e-6]
  int64_t non_finite = 0;        // referenced vertices with a non-finite POSITION or TEXCOORD_0
  int charts = 0;                // connected components of faces sharing a UV vertex
  int64_t flipped_triangles =
      0;  // faces of the chart's minority UV orientation or |UV area| < 1e-12
  int64_t degenerate_triangles = 0;  // of those, the ones with |UV area| < 1e-12 (or non-finite)
  int64_t overlapping_texels = 0;    // texel centres strictly inside two overlapping faces (§2)
  double coverage = 0;     // fraction of texel centres inside or on some face's UV triangle
  double stretch = 0;      // normalized L2 stretch, 1 = isometric up to scale (0 if no valid face)
  double utilization = 0;  // sum over faces of |UV area| / texture area (1 in [0,1]^2 units)

  // No out-of-range or non-finite coordinate, no flipped triangle, no overlapping texel.
  bool valid() const {
    return has_uv && out_of_range_uvs == 0 && non_finite == 0 && flipped_triangles == 0 &&
           overlapping_texels == 0;
  }
};

// Per docs/FORMAT.md §2 and §6, for a width x height texture.
// - A UV vertex is a vertex identified by its (POSITION, TEXCOORD_0) values, bit-identical after
//   -0.0 = +0.0; charts are the connected components of faces sharing a UV vertex.
// - Flipped: within a chart the orientation (sign of the signed UV area) held by fewer faces is the
//   minority; on a tie in count, the orientation of smaller total |UV area|; on a tie in both,
//   negative. Faces with |UV area| < 1e-12 are flipped (and degenerate) and do not vote.
// - Overlap: a texel centre ((i + 0.5) / W, (j + 0.5) / H) strictly inside two faces that are in
//   different charts, or in the same chart and share no UV vertex; each such texel counts once.
// - Stretch: sqrt(sum A_f (G_f^2 + g_f^2) / 2 / sum A_f) * sqrt(sum A'_f / sum A_f) with A_f the
// 3-D
//   area, A'_f the texel-space area (u * W, v * H), G_f, g_f the singular values of the map from
//   texel space to the surface; faces with |UV area| < 1e-12 are left out.
// Preconditions: face indices in range, width, height >= 1. Cost O(#F + texels of the face
// bounding boxes); 4096^2 textures are fine.
AtlasCheck checkAtlas(Mesh const& mesh, int width, int height,
                      AtlasCheckOptions const& options = {});

// checkAtlas that reports tick(fraction done) every band of 128 texel rows and stops (CANCELLED)
// when it returns false: for large textures inside a job that may be cancelled.
Result<AtlasCheck> checkAtlasWithProgress(Mesh const& mesh, int width, int height,
                                          AtlasCheckOptions const& options,
                                          std::function<bool(double)> const& tick);

// Per vertex: the id of its UV vertex (equal ids = bit-identical POSITION and TEXCOORD_0 after
// -0.0 = +0.0), ids numbered 0.. in order of first appearance. Precondition: mesh.hasUV().
std::vector<int> uvVertexIds(Mesh const& mesh);

// Per face: its chart id (0.. in order of the chart's smallest face), and the number of charts.
std::vector<int> uvCharts(Mesh const& mesh, int* num_charts = nullptr);

}  // namespace sigparam
