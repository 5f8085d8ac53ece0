#include "sigparam/metric/canonical_frame.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace sigparam {

CanonicalFrame canonicalTriangle(Eigen::Vector3d const& p0, Eigen::Vector3d const& p1,
                                 Eigen::Vector3d const& p2) {
  CanonicalFrame fr;
  Eigen::Vector3d const e1 = p1 - p0;
  Eigen::Vector3d const e2 = p2 - p0;
  double const l1 = e1.norm();
  if (!(l1 > 0) || !std::isfinite(l1)) return fr;
  Eigen::Vector3d const a0 = e1 / l1;
  double const x2 = e2.dot(a0);
  Eigen::Vector3d const perp = e2 - x2 * a0;
  double const y2 = perp.norm();
  // Relative test: rounding leaves a height of ~1e-16 * length on collinear corners.
  if (!(y2 > 1e-12 * std::max(l1, e2.norm())) || !std::isfinite(y2) || !std::isfinite(x2)) return fr;
  fr.x[0] = Eigen::Vector2d(0, 0);
  fr.x[1] = Eigen::Vector2d(l1, 0);
  fr.x[2] = Eigen::Vector2d(x2, y2);
  fr.edge_matrix << l1, x2, 0, y2;
  fr.axis[0] = a0;
  fr.axis[1] = perp / y2;
  fr.valid = true;
  return fr;
}

Eigen::Vector2d unfoldPoint(Eigen::Vector3d const& q, Eigen::Vector3d const& a3,
                            Eigen::Vector3d const& b3, Eigen::Vector2d const& a2,
                            Eigen::Vector2d const& b2, Eigen::Vector2d const& away) {
  Eigen::Vector3d const e3 = b3 - a3;
  double const len = e3.norm();
  Eigen::Vector3d const d3 = q - a3;
  // Coordinates of q relative to the segment: along it and its distance from the segment's line.
  double const along = d3.dot(e3) / len;
  double const height = d3.cross(e3).norm() / len;
  Eigen::Vector2d const dir = (b2 - a2) / (b2 - a2).norm();
  Eigen::Vector2d normal(-dir.y(), dir.x());
  if (normal.dot(away - a2) > 0) normal = -normal;
  return a2 + along * dir + height * normal;
}

CanonicalFrame canonicalFrame(Mesh const& mesh, FaceAdjacency const& adj,
                              std::vector<int> const& weld, int f) {
  auto pos = [&](int v) -> Eigen::Vector3d { return mesh.V.row(v).transpose(); };
  CanonicalFrame fr =
      canonicalTriangle(pos(mesh.F(f, 0)), pos(mesh.F(f, 1)), pos(mesh.F(f, 2)));
  if (!fr.valid) return fr;
  for (int i = 0; i < 3; ++i) {
    int const n = adj.neighbour[f][i];
    int const j = adj.neighbour_edge[f][i];
    if (n < 0 || j < 0) continue;
    int const fa = mesh.F(f, (i + 1) % 3), fb = mesh.F(f, (i + 2) % 3);
    int const na = mesh.F(n, (j + 1) % 3), nb = mesh.F(n, (j + 2) % 3);
    bool const same = (weld[na] == weld[fa] && weld[nb] == weld[fb]) ||
                      (weld[na] == weld[fb] && weld[nb] == weld[fa]);
    if (!same) continue;
    Eigen::Vector2d const u = unfoldPoint(pos(mesh.F(n, j)), pos(fa), pos(fb), fr.x[(i + 1) % 3],
                                          fr.x[(i + 2) % 3], fr.x[i]);
    if (!u.allFinite()) continue;
    fr.unfolded[i] = u;
    fr.has_neighbour[i] = true;
  }
  return fr;
}

}  // namespace sigparam
