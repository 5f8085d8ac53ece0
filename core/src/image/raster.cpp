#include "sigparam/image/raster.h"

#include <algorithm>
#include <cmath>

#include "sigparam/util/parallel.h"

namespace sigparam {

double edgeFunction(Eigen::Vector2d const& a, Eigen::Vector2d const& b, Eigen::Vector2d const& p) {
  bool const swap = (b.x() < a.x()) || (b.x() == a.x() && b.y() < a.y());
  Eigen::Vector2d const& s = swap ? b : a;
  Eigen::Vector2d const& t = swap ? a : b;
  double const o = (t.x() - s.x()) * (p.y() - s.y()) - (t.y() - s.y()) * (p.x() - s.x());
  return swap ? -o : o;
}

Eigen::Vector3d uvBarycentric(Mesh const& mesh, int f, Eigen::Vector2d const& q) {
  Eigen::Vector2d const a = mesh.UV.row(mesh.F(f, 0)).transpose();
  Eigen::Vector2d const b = mesh.UV.row(mesh.F(f, 1)).transpose();
  Eigen::Vector2d const c = mesh.UV.row(mesh.F(f, 2)).transpose();
  Eigen::Vector2d const e1 = b - a, e2 = c - a, d = q - a;
  double const det = e1.x() * e2.y() - e1.y() * e2.x();
  assert(det != 0);
  double const b1 = (d.x() * e2.y() - d.y() * e2.x()) / det;
  double const b2 = (e1.x() * d.y() - e1.y() * d.x()) / det;
  return {1.0 - b1 - b2, b1, b2};
}

Result<Raster> rasterize(Mesh const& mesh, int width, int height, RasterOptions const& options) {
  assert(mesh.hasUV() && width >= 1 && height >= 1);
  Raster r;
  r.width = width;
  r.height = height;
  r.face.assign(size_t(width) * height, -1);
  // Bands of 128 rows: each texel is written by its band only, so any band count gives the same
  // raster, and a band is short enough to check for a stop between bands.
  constexpr int kBandRows = 128;
  int const nbands = (height + kBandRows - 1) / kBandRows;
  // The faces of each band (those whose rows may meet it), in increasing order.
  std::vector<std::vector<int>> faces_of(static_cast<size_t>(nbands));
  for (int f = 0; f < mesh.numFaces(); ++f) {
    double lo = INFINITY, hi = -INFINITY;
    for (int k = 0; k < 3; ++k) {
      double const y = mesh.UV(mesh.F(f, k), 1) * height - 0.5;
      lo = std::min(lo, y);
      hi = std::max(hi, y);
    }
    if (!std::isfinite(lo) || !std::isfinite(hi) || hi < 0 || lo > height - 1) continue;
    int const b0 = std::max(0, static_cast<int>(std::floor(lo)) - 1) / kBandRows;
    int const b1 = std::min(height - 1, static_cast<int>(std::ceil(hi)) + 1) / kBandRows;
    for (int b = b0; b <= b1; ++b) faces_of[static_cast<size_t>(b)].push_back(f);
  }
  auto band = [&](int t) {
    int const row_begin = t * kBandRows;
    int const row_end = std::min(height, row_begin + kBandRows);
    for (int f : faces_of[static_cast<size_t>(t)]) {
      rasterizeFace(mesh, f, width, height, row_begin, row_end, [&](int i, int j, int face, bool) {
        int& slot = r.face[size_t(j) * width + i];
        if (slot < 0) slot = face;  // faces visited in increasing order: the smallest wins
      });
    }
  };
  if (!parallelFor(nbands, options.threads, [&](int64_t t) { band(int(t)); }, options.tick)) {
    return cancelled("rasterize: cancelled");
  }
  return r;
}

}  // namespace sigparam
