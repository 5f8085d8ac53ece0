// Test-only mesh generators for the signal tests.
#pragma once

#include <cmath>
#include <map>
#include <random>
#include <tuple>
#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"

namespace sigparam::test {

// Grid of nx by ny cells over [x0,x1] × [y0,y1] in the plane z = a·x + c (counter-clockwise seen
// from +z); diagonal `flip` chooses which diagonal splits each cell.
inline Mesh gridMesh(int nx, int ny, double x0, double x1, double y0, double y1, bool flip,
                     double a = 0, double c = 0) {
  Mesh m;
  m.V.resize((nx + 1) * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      double const x = x0 + (x1 - x0) * i / nx, y = y0 + (y1 - y0) * j / ny;
      m.V.row(j * (nx + 1) + i) << x, y, a * x + c;
    }
  m.F.resize(2 * nx * ny, 3);
  int f = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      int const v00 = j * (nx + 1) + i, v10 = v00 + 1, v01 = v00 + nx + 1, v11 = v01 + 1;
      if (!flip) {
        m.F.row(f++) << v00, v10, v11;
        m.F.row(f++) << v00, v11, v01;
      } else {
        m.F.row(f++) << v00, v10, v01;
        m.F.row(f++) << v10, v11, v01;
      }
    }
  m.face_primitive.assign(m.F.rows(), 0);
  return m;
}

// Unit sphere from an octahedron, each face split into n² triangles, vertices projected to the
// sphere and shared between faces.
inline Mesh sphereMesh(int n) {
  Eigen::Vector3d const o[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  int const faces[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                           {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  std::map<std::tuple<long long, long long, long long>, int> index;
  std::vector<Eigen::Vector3d> verts;
  std::vector<Eigen::Vector3i> tris;
  auto vid = [&](Eigen::Vector3d p) {
    p.normalize();
    auto key = std::make_tuple(std::llround(p.x() * 1e9), std::llround(p.y() * 1e9),
                               std::llround(p.z() * 1e9));
    auto it = index.find(key);
    if (it != index.end()) return it->second;
    int const id = static_cast<int>(verts.size());
    verts.push_back(p);
    index.emplace(key, id);
    return id;
  };
  for (auto const& fc : faces) {
    Eigen::Vector3d const A = o[fc[0]], B = o[fc[1]], C = o[fc[2]];
    auto pt = [&](int i, int j) {  // i steps toward B, j toward C
      return (A * (n - i - j) + B * i + C * j) / n;
    };
    for (int j = 0; j < n; ++j)
      for (int i = 0; i + j < n; ++i) {
        tris.emplace_back(vid(pt(i, j)), vid(pt(i + 1, j)), vid(pt(i, j + 1)));
        if (i + j + 1 < n) tris.emplace_back(vid(pt(i + 1, j)), vid(pt(i + 1, j + 1)), vid(pt(i, j + 1)));
      }
  }
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(verts.size()), 3);
  for (size_t i = 0; i < verts.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = verts[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t i = 0; i < tris.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = tris[i].transpose();
  m.face_primitive.assign(tris.size(), 0);
  return m;
}

// count random points on random faces; bary in the triangle, or up to `outside` beyond its edges.
inline std::vector<SurfacePoint> randomPoints(Mesh const& m, int count, unsigned seed,
                                              double outside = 0) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> face(0, m.numFaces() - 1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<SurfacePoint> pts(static_cast<size_t>(count));
  for (auto& p : pts) {
    p.face = face(rng);
    double a = u(rng), b = u(rng);
    if (a + b > 1) { a = 1 - a; b = 1 - b; }
    double const s = 1 + 3 * outside;
    a = a * s - outside;
    b = b * s - outside;
    p.bary = Eigen::Vector3d(1 - a - b, a, b);
  }
  return pts;
}

inline Eigen::Vector3d pointOf(Mesh const& m, SurfacePoint const& p) {
  return p.bary[0] * m.V.row(m.F(p.face, 0)).transpose() + p.bary[1] * m.V.row(m.F(p.face, 1)).transpose() +
         p.bary[2] * m.V.row(m.F(p.face, 2)).transpose();
}

}  // namespace sigparam::test
