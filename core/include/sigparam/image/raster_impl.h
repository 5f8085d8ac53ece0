// Implementation of the rasterizeFace template (included by raster.h; not a public header).
#pragma once

#include <algorithm>
#include <cmath>

namespace sigparam {

template <typename Visit>
void rasterizeFace(Mesh const& mesh, int f, int width, int height, int row_begin, int row_end,
                   Visit&& visit) {
  Eigen::Vector2d const a = mesh.UV.row(mesh.F(f, 0)).transpose();
  Eigen::Vector2d const b = mesh.UV.row(mesh.F(f, 1)).transpose();
  Eigen::Vector2d const c = mesh.UV.row(mesh.F(f, 2)).transpose();
  if (!a.allFinite() || !b.allFinite() || !c.allFinite()) return;
  double const area2 = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
  if (area2 == 0.0 || !std::isfinite(area2)) return;
  double const sgn = area2 > 0 ? 1.0 : -1.0;
  double const umin = std::min({a.x(), b.x(), c.x()}), umax = std::max({a.x(), b.x(), c.x()});
  double const vmin = std::min({a.y(), b.y(), c.y()}), vmax = std::max({a.y(), b.y(), c.y()});
  // Texel centres (i + 0.5) / W in [umin, umax]; one texel of slack, the edge test decides.
  auto lo = [](double t, int n) {
    double x = std::floor(t * n - 0.5) - 1;
    return static_cast<int>(std::clamp(x, 0.0, double(n - 1)));
  };
  auto hi = [](double t, int n) {
    double x = std::ceil(t * n - 0.5) + 1;
    return static_cast<int>(std::clamp(x, 0.0, double(n - 1)));
  };
  if (umax < 0 || vmax < 0 || umin > 1 || vmin > 1) return;
  int const i0 = lo(umin, width), i1 = hi(umax, width);
  int const j0 = std::max(lo(vmin, height), row_begin),
            j1 = std::min(hi(vmax, height), row_end - 1);
  // The three edge functions of edgeFunction() with the canonical order decided once per edge
  // (same arithmetic, hence the same bits, as edgeFunction).
  struct Edge {
    double sx, sy, dx, dy, sign;
  };
  auto makeEdge = [sgn](Eigen::Vector2d const& p, Eigen::Vector2d const& q) {
    bool const swap = (q.x() < p.x()) || (q.x() == p.x() && q.y() < p.y());
    Eigen::Vector2d const& s = swap ? q : p;
    Eigen::Vector2d const& t = swap ? p : q;
    return Edge{s.x(), s.y(), t.x() - s.x(), t.y() - s.y(), swap ? -sgn : sgn};
  };
  Edge const e[3] = {makeEdge(b, c), makeEdge(c, a), makeEdge(a, b)};
  for (int j = j0; j <= j1; ++j) {
    double const py = (j + 0.5) / height;
    double ry[3];
    for (int k = 0; k < 3; ++k) ry[k] = py - e[k].sy;
    for (int i = i0; i <= i1; ++i) {
      double const px = (i + 0.5) / width;
      double const e0 = e[0].sign * (e[0].dx * ry[0] - e[0].dy * (px - e[0].sx));
      if (e0 < 0) continue;
      double const e1 = e[1].sign * (e[1].dx * ry[1] - e[1].dy * (px - e[1].sx));
      if (e1 < 0) continue;
      double const e2 = e[2].sign * (e[2].dx * ry[2] - e[2].dy * (px - e[2].sx));
      if (e2 < 0) continue;
      visit(i, j, f, e0 > 0 && e1 > 0 && e2 > 0);
    }
  }
}

}  // namespace sigparam
