#include "sigparam/image/raster.h"

#include <gtest/gtest.h>

#include <random>

namespace sigparam {
namespace {

// The unit square as two triangles; the diagonal passes through texel centres when W == H.
Mesh fullSquare(bool flip_second = false) {
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  m.UV.resize(4, 2);
  m.UV << 0, 0, 1, 0, 1, 1, 0, 1;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 2, 3;
  if (flip_second) m.F.row(1) << 0, 3, 2;  // clockwise in UV: covered all the same
  return m;
}

TEST(Raster, TwoTriangleSquareCoversEveryCentreExactlyOnce) {
  for (bool flip : {false, true}) {
    for (auto [w, h] : {std::pair{16, 16}, {17, 17}, {13, 7}, {1, 1}}) {
      Mesh m = fullSquare(flip);
      Raster r = *rasterize(m, w, h);
      std::vector<int> inclusive(size_t(w) * h, 0), strict(size_t(w) * h, 0);
      for (int f = 0; f < 2; ++f) {
        rasterizeFace(m, f, w, h, 0, h, [&](int i, int j, int, bool s) {
          ++inclusive[size_t(j) * w + i];
          strict[size_t(j) * w + i] += s;
        });
      }
      int on_diagonal = 0;
      for (int j = 0; j < h; ++j) {
        for (int i = 0; i < w; ++i) {
          size_t t = size_t(j) * w + i;
          ASSERT_GE(r.face[t], 0) << i << "," << j;
          EXPECT_LE(strict[t], 1);
          EXPECT_GE(inclusive[t], 1);
          double u = (i + 0.5) / w, v = (j + 0.5) / h;
          if (u == v) {
            ++on_diagonal;
            EXPECT_EQ(r.face[t], 0);  // shared edge: the smaller face index
            EXPECT_EQ(inclusive[t], 2);
          } else {
            EXPECT_EQ(r.face[t], u > v ? 0 : 1);
            EXPECT_EQ(inclusive[t], 1);
          }
        }
      }
      if (w == h) EXPECT_EQ(on_diagonal, w);
    }
  }
}

// A perturbed grid triangulation of the square: the edge test is watertight (no centre missed on
// interior edges, none strictly inside two faces).
TEST(Raster, PerturbedGridIsWatertight) {
  int const n = 9;
  Mesh m;
  m.V.resize((n + 1) * (n + 1), 3);
  m.UV.resize((n + 1) * (n + 1), 2);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> d(-0.3, 0.3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double u = double(i) / n, v = double(j) / n;
      if (i > 0 && i < n) u += d(rng) / n;
      if (j > 0 && j < n) v += d(rng) / n;
      m.UV.row(j * (n + 1) + i) << u, v;
      m.V.row(j * (n + 1) + i) << u, v, 0;
    }
  m.F.resize(2 * n * n, 3);
  int f = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      int a = j * (n + 1) + i, b = a + 1, c = a + n + 2, e = a + n + 1;
      m.F.row(f++) << a, b, c;
      m.F.row(f++) << a, c, e;
    }
  int const w = 257, h = 263;
  RasterOptions two;
  two.threads = 2;
  Raster r = *rasterize(m, w, h, two);
  Raster r1 = *rasterize(m, w, h);
  EXPECT_EQ(r.face, r1.face);  // thread count does not matter
  std::vector<int> strict(size_t(w) * h, 0);
  for (int g = 0; g < m.numFaces(); ++g)
    rasterizeFace(m, g, w, h, 0, h,
                  [&](int i, int j, int, bool s) { strict[size_t(j) * w + i] += s; });
  for (size_t t = 0; t < r.face.size(); ++t) {
    ASSERT_GE(r.face[t], 0) << t;
    ASSERT_LE(strict[t], 1) << t;
    // The owner really contains the centre (barycentrics >= 0 up to rounding).
    Eigen::Vector3d b = uvBarycentric(m, r.face[t], texelCentre(int(t % w), int(t / w), w, h));
    EXPECT_GE(b.minCoeff(), -1e-12);
  }
}

}  // namespace
}  // namespace sigparam
