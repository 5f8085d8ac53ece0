#include "sigparam/atlas/pack.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace sigparam {
namespace {

PackChart square(double size, double weight) {
  PackChart c;
  c.uv.resize(4, 2);
  c.uv << 0, 0, size, 0, size, size, 0, size;
  c.F.resize(2, 3);
  c.F << 0, 1, 2, 0, 2, 3;
  c.weight = weight;
  return c;
}

PackChart lShape(double weight) {
  PackChart c;
  c.uv.resize(8, 2);
  c.uv << 0, 0, 2, 0, 2, 1, 1, 1, 1, 2, 0, 2, 1, 0, 0, 1;
  c.F.resize(4, 3);
  c.F << 0, 6, 7, 6, 2, 3, 7, 3, 5, 3, 4, 5;  // a rough L of four triangles
  c.weight = weight;
  return c;
}

// Texels whose centre lies inside some triangle of each chart; checks in-range UVs and returns the
// minimum Chebyshev texel distance between texels of different charts (by brute force).
int minTexelGap(PackResult const& r, std::vector<PackChart> const& charts, int W, int H) {
  std::vector<int> owner(W * H, -1);
  auto inside = [](Eigen::Vector2d p, Eigen::Vector2d a, Eigen::Vector2d b, Eigen::Vector2d c) {
    auto cross = [](Eigen::Vector2d u, Eigen::Vector2d v) { return u.x() * v.y() - u.y() * v.x(); };
    double d1 = cross(b - a, p - a), d2 = cross(c - b, p - b), d3 = cross(a - c, p - c);
    return (d1 >= 0 && d2 >= 0 && d3 >= 0) || (d1 <= 0 && d2 <= 0 && d3 <= 0);
  };
  for (size_t c = 0; c < charts.size(); ++c) {
    for (int v = 0; v < r.uv[c].rows(); ++v) {
      EXPECT_GE(r.uv[c](v, 0), 0.0);
      EXPECT_LE(r.uv[c](v, 0), 1.0);
      EXPECT_GE(r.uv[c](v, 1), 0.0);
      EXPECT_LE(r.uv[c](v, 1), 1.0);
    }
    for (int f = 0; f < charts[c].F.rows(); ++f) {
      Eigen::Vector2d a = r.uv[c].row(charts[c].F(f, 0)).transpose().cwiseProduct(Eigen::Vector2d(W, H));
      Eigen::Vector2d b = r.uv[c].row(charts[c].F(f, 1)).transpose().cwiseProduct(Eigen::Vector2d(W, H));
      Eigen::Vector2d cc = r.uv[c].row(charts[c].F(f, 2)).transpose().cwiseProduct(Eigen::Vector2d(W, H));
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
          if (inside({x + 0.5, y + 0.5}, a, b, cc)) {
            EXPECT_TRUE(owner[y * W + x] == -1 || owner[y * W + x] == int(c)) << "overlap at " << x << "," << y;
            owner[y * W + x] = int(c);
          }
    }
  }
  int gap = 1 << 30;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      int o = owner[y * W + x];
      if (o < 0) continue;
      for (int yy = std::max(0, y - 4); yy < std::min(H, y + 5); ++yy)
        for (int xx = std::max(0, x - 4); xx < std::min(W, x + 5); ++xx) {
          int p = owner[yy * W + xx];
          if (p >= 0 && p != o) gap = std::min(gap, std::max(std::abs(xx - x), std::abs(yy - y)) - 1);
        }
    }
  return gap;
}

TEST(Pack, SingleChartFillsTheTextureUpToTheGutter) {
  std::vector<PackChart> charts{square(3.0, 1.0)};
  PackOptions o;
  o.width = o.height = 64;
  o.gutter = 2;
  Result<PackResult> r = packCharts(charts, o);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  // The square's texel footprint is at most 62x62 (gutter margin only matters between charts, but the
  // conservative raster needs its texel rows): utilization well above 0.85.
  EXPECT_GT(r->utilization, 0.85);
  EXPECT_LE(r->utilization, 1.0);
}

TEST(Pack, ManyChartsKeepTheGutterAndStayInRange) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  std::vector<PackChart> charts;
  for (int i = 0; i < 12; ++i) charts.push_back(square(u(rng), u(rng)));
  for (int i = 0; i < 6; ++i) charts.push_back(lShape(u(rng)));
  PackOptions o;
  o.width = o.height = 128;
  o.gutter = 2;
  Result<PackResult> r = packCharts(charts, o);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_GE(minTexelGap(*r, charts, o.width, o.height), 2);
  EXPECT_GT(r->utilization, 0.45);
}

TEST(Pack, AreaFollowsWeights) {
  std::vector<PackChart> charts{square(1.0, 1.0), square(1.0, 4.0)};
  PackOptions o;
  o.width = o.height = 256;
  Result<PackResult> r = packCharts(charts, o);
  ASSERT_TRUE(r.isOk());
  double s0 = r->placement[0].scale, s1 = r->placement[1].scale;
  EXPECT_NEAR(s1 * s1 / (s0 * s0), 4.0, 1e-9);
}

TEST(Pack, RejectsBadInput) {
  std::vector<PackChart> charts{square(0.0, 1.0)};
  EXPECT_FALSE(packCharts(charts, PackOptions{}).isOk());
  EXPECT_FALSE(packCharts({}, PackOptions{}).isOk());
}

// Many small charts (fewer than 1,000 texels each): with two threads the scale search runs one step
// ahead instead of sharing the rotations out; the result is the one of one thread, texel for texel.
TEST(Pack, ManySmallChartsPackTheSameWhateverTheThreads) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  std::vector<PackChart> charts;
  for (int i = 0; i < 60; ++i) charts.push_back(i % 3 ? square(u(rng), u(rng)) : lShape(u(rng)));
  PackOptions o;
  o.width = o.height = 96;  // 9,216 texels, 154 per chart
  o.gutter = 1;
  o.threads = 1;
  Result<PackResult> one = packCharts(charts, o);
  o.threads = 2;
  Result<PackResult> two = packCharts(charts, o);
  ASSERT_TRUE(one.isOk() && two.isOk()) << one.status().toString() << two.status().toString();
  ASSERT_EQ(one->uv.size(), two->uv.size());
  for (size_t c = 0; c < one->uv.size(); ++c) {
    EXPECT_EQ(one->uv[c], two->uv[c]) << c;
    EXPECT_EQ(one->placement[c].rotation, two->placement[c].rotation) << c;
  }
  EXPECT_EQ(one->utilization, two->utilization);
  EXPECT_GE(minTexelGap(*two, charts, o.width, o.height), 1);
}

// More charts than the texture holds with their gutters (each at least (2g + 1)² texels): refused
// with RESOURCE_EXHAUSTED, the count and what would fit them.
TEST(Pack, TooManyChartsForTheTextureAreRefusedWithTheCount) {
  {
    std::vector<PackChart> charts(300, square(1.0, 1.0));
    PackOptions o;
    o.width = o.height = 16;  // 256 texels; each chart's lookups read one texel at least
    o.gutter = 2;
    o.bilinear_gutter = true;
    Result<PackResult> r = packCharts(charts, o);
    ASSERT_FALSE(r.isOk());
    EXPECT_EQ(r.status().code(), StatusCode::kResourceExhausted);
    EXPECT_NE(r.status().message().find("the 300 charts do not fit into 16x16"), std::string::npos) << r.status().message();
    EXPECT_NE(r.status().message().find("300 in all"), std::string::npos) << r.status().message();
  }
  std::vector<PackChart> charts(200, square(1.0, 1.0));
  PackOptions o;
  o.width = o.height = 32;  // 1024 texels; 200 charts × 25 need 5000
  o.gutter = 2;
  Result<PackResult> r = packCharts(charts, o);
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(r.status().message().find("the 200 charts do not fit into 32x32"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("5000 in all"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace sigparam

namespace sigparam {
namespace {

// Random star-shaped polygons (fans): concave charts with several runs per texel row.
std::vector<PackChart> stars(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<PackChart> charts;
  for (int i = 0; i < count; ++i) {
    int const n = 5 + static_cast<int>(u(rng) * 12);
    PackChart c;
    c.uv.resize(n + 1, 2);
    c.uv.row(0) << 0, 0;
    for (int k = 0; k < n; ++k) {
      double const a = 2 * M_PI * k / n, r = 0.2 + u(rng);
      c.uv.row(k + 1) << r * std::cos(a), r * std::sin(a) * (0.2 + u(rng));
    }
    c.F.resize(n, 3);
    for (int k = 0; k < n; ++k) c.F.row(k) << 0, 1 + k, 1 + (k + 1) % n;
    c.weight = 0.1 + u(rng);
    charts.push_back(c);
  }
  return charts;
}

TEST(Pack, ConcaveChartsNeverShareATexel) {
  std::vector<PackChart> const charts = stars(40, 11);
  for (int gutter : {0, 1, 3}) {
    PackOptions o;
    o.width = 200;
    o.height = 150;
    o.gutter = gutter;
    Result<PackResult> r = packCharts(charts, o);  // packCharts verifies its own invariant
    ASSERT_TRUE(r.isOk()) << r.status().toString();
    EXPECT_GE(minTexelGap(*r, charts, o.width, o.height), gutter);
    // Spiky random stars pack loosely; a regression to bounding-box packing would fall below this.
    EXPECT_GT(r->utilization, 0.3) << "gutter " << gutter;
  }
}

// With bilinear_gutter and g >= 2 the packer keeps apart what bilinear filtering reads (pack.cpp, packingShape):
// no texel is read by lookups inside two charts, and g − 2 texels lie between the texels they read.
// That is tighter than footprints g texels apart: some charts' conservative footprints come closer.
TEST(Pack, BilinearLookupsInTwoChartsNeverReadOneTexel) {
  std::vector<PackChart> charts = stars(40, 11);
  for (int gutter : {2, 4}) {
    PackOptions o;
    o.width = 200;
    o.height = 150;
    o.gutter = gutter;
    o.bilinear_gutter = true;
    Result<PackResult> r = packCharts(charts, o);
    ASSERT_TRUE(r.isOk()) << r.status().toString();
    int const W = o.width, H = o.height;
    // Per texel: the chart whose lookups read it (dense barycentric samples of every triangle, the
    // four texels of docs/FORMAT.md §3 with a positive weight); and each chart's conservative footprint.
    std::vector<int> reader(W * H, -1), foot(W * H, -1);
    for (size_t c = 0; c < charts.size(); ++c) {
      for (int f = 0; f < charts[c].F.rows(); ++f) {
        Eigen::Vector2d p[3];
        for (int k = 0; k < 3; ++k) p[k] = r->uv[c].row(charts[c].F(f, k)).transpose().cwiseProduct(Eigen::Vector2d(W, H));
        int const n = 60;
        for (int a = 0; a <= n; ++a)
          for (int b = 0; a + b <= n; ++b) {
            Eigen::Vector2d const q = p[0] + (p[1] - p[0]) * a / double(n) + (p[2] - p[0]) * b / double(n);
            int const fx = static_cast<int>(std::floor(q.x())), fy = static_cast<int>(std::floor(q.y()));
            foot[fy * W + fx] = static_cast<int>(c);
            double const x = q.x() - 0.5, y = q.y() - 0.5;
            int const i0 = static_cast<int>(std::floor(x)), j0 = static_cast<int>(std::floor(y));
            for (int dj = 0; dj < 2; ++dj)
              for (int di = 0; di < 2; ++di) {
                double const w = (di ? x - i0 : 1 - (x - i0)) * (dj ? y - j0 : 1 - (y - j0));
                int const i = std::clamp(i0 + di, 0, W - 1), j = std::clamp(j0 + dj, 0, H - 1);
                if (w <= 1e-9) continue;
                int& rd = reader[j * W + i];
                ASSERT_TRUE(rd == -1 || rd == static_cast<int>(c))
                    << "gutter " << gutter << ": charts " << rd << " and " << c << " read texel " << i << "," << j;
                rd = static_cast<int>(c);
              }
          }
      }
    }
    // Texels read by two different charts lie more than g − 2 apart; footprints come within g + 1.
    int read_gap = 1 << 30, foot_gap = 1 << 30;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int yy = std::max(0, y - 4); yy < std::min(H, y + 5); ++yy)
          for (int xx = std::max(0, x - 4); xx < std::min(W, x + 5); ++xx) {
            int const d = std::max(std::abs(xx - x), std::abs(yy - y));
            int const a = reader[y * W + x], b = reader[yy * W + xx];
            if (a >= 0 && b >= 0 && a != b) read_gap = std::min(read_gap, d);
            int const fa = foot[y * W + x], fb = foot[yy * W + xx];
            if (fa >= 0 && fb >= 0 && fa != fb) foot_gap = std::min(foot_gap, d);
          }
    EXPECT_GT(read_gap, gutter - 2) << "gutter " << gutter;
    EXPECT_LE(foot_gap, gutter) << "gutter " << gutter << ": packed no tighter than footprints " << gutter << " apart";
  }
}

}  // namespace
}  // namespace sigparam
