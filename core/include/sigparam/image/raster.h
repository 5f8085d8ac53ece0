// Which triangle covers each texel centre of a W x H texture (docs/FORMAT.md §3: texel (i, j) has
// its centre at ((i + 0.5) / W, (j + 0.5) / H)). Scanline over each triangle's texel bounding box.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/util/status.h"

namespace sigparam {

// Centre of texel (i, j) in UV, exactly as every bake / eval function computes it.
inline Eigen::Vector2d texelCentre(int i, int j, int width, int height) {
  return {(i + 0.5) / width, (j + 0.5) / height};
}

// Barycentric coordinates of point q w.r.t. the UV triangle of face f (extrapolated outside it).
// Precondition: mesh has UVs and the face's UV area is non-zero.
Eigen::Vector3d uvBarycentric(Mesh const& mesh, int f, Eigen::Vector2d const& q);

// Watertight edge functions: edgeFunction(a, b, p) = orient2d(a, b, p) computed with a and b in a
// canonical (lexicographic) order and negated as needed, so that the two triangles sharing an edge
// with bit-identical endpoints see exactly opposite values: no centre on a shared edge is missed by
// both or strictly inside both.
double edgeFunction(Eigen::Vector2d const& a, Eigen::Vector2d const& b, Eigen::Vector2d const& p);

struct RasterOptions {
  int threads = 1;  // worker threads (the result does not depend on it); default 1
  // Called with the share of the rows done, at least every band of 128 rows; returning false stops
  // the rasterization (CANCELLED). Default: none.
  std::function<bool(double)> tick;
};

// face[j * width + i]: the face whose UV triangle contains the centre of texel (i, j) (inside or
// on its border), or -1. A centre covered by several faces belongs to the smallest face index.
// Faces with non-finite UVs or zero UV area are skipped. Precondition: mesh.hasUV(), width,
// height >= 1.
struct Raster {
  int width = 0;
  int height = 0;
  std::vector<int> face;  // width * height
};

Result<Raster> rasterize(Mesh const& mesh, int width, int height, RasterOptions const& options = {});

// Calls visit(i, j, f, inside_strictly) for every texel centre (i, j) in rows [row_begin, row_end)
// that face f's UV triangle covers (inside or on its border), in order of increasing j then i.
// Returns nothing for faces with non-finite UVs or zero UV area. Used by rasterize and checkAtlas.
template <typename Visit>
void rasterizeFace(Mesh const& mesh, int f, int width, int height, int row_begin, int row_end,
                   Visit&& visit);

}  // namespace sigparam

#include "sigparam/image/raster_impl.h"
