// The multiresolution hierarchy: its levels are nested disks embedded at the UVs they are built
// from; the restricted tensors give the chart's energies exactly there and under any affine map of
// the texture (the affine rule, against recomputation on the chart itself); prolongation gives back
// those UVs and any affine map of them, but at the outline; the build can be cancelled.
#include "sigparam/param/chart_hierarchy.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/param/param_test_support.h"
#include "sigparam/param/chart_energy.h"
#include "sigparam/param/embedding.h"
#include "sigparam/param/parameterize_chart.h"

namespace sigparam {
namespace {

using param_test::loadChartProblem;

// nefertiti-high (8,992 faces, a disk) with the analytic quadratic signal's tensors, at its stretch
// optimum (where parameterizeChart builds the hierarchy; its outline is not convex there).
struct Chart {
  ChartProblem problem = loadChartProblem("nefertiti-high.glb");
  MatrixX2d uv = stretchOptimum(problem);
  static MatrixX2d stretchOptimum(ChartProblem const& p) {
    ParamOptions o;
    o.metric = ParamMetric::kStretch;
    o.normalize_scale = false;
    return parameterizeChart(p, o).value().uv;
  }
};

// Levels down to at least 100 vertices: two below the chart itself on nefertiti-high.
HierarchyOptions deep() {
  HierarchyOptions o;
  o.coarsest_vertices = 100;
  return o;
}

// A planar chart of two W×H grids joined at their right end, with a slit of width `gap` between
// them whose sides zigzag by ±delta: collapses on one side of the slit must not cross the other.
struct SlitChart {
  MatrixX3i F;
  MatrixX2d uv;
  SlitChart(int W, int H, double delta, double gap) {
    int const joined = W - 4;  // the last columns are one grid
    std::vector<Eigen::Vector2d> P;
    auto zigzag = [&](int x) { return x > 0 && x < joined ? delta * (x % 2 ? 1 : -1) : 0.0; };
    std::vector<std::vector<int>> lower(H + 1, std::vector<int>(W + 1)), upper = lower;
    for (int j = 0; j <= H; ++j)
      for (int x = 0; x <= W; ++x) {
        double y = j - H;
        if (j == H) y = x < joined ? -gap / 2 + zigzag(x) : 0;
        lower[j][x] = static_cast<int>(P.size());
        P.emplace_back(x, y);
      }
    for (int j = 0; j <= H; ++j)
      for (int x = 0; x <= W; ++x) {
        if (j == 0 && x >= joined) {
          upper[j][x] = lower[H][x];
          continue;
        }
        upper[j][x] = static_cast<int>(P.size());
        P.emplace_back(x, j == 0 ? gap / 2 + zigzag(x) : j);
      }
    std::vector<Eigen::Vector3i> T;
    for (auto const* g : {&lower, &upper})
      for (int j = 0; j < H; ++j)
        for (int x = 0; x < W; ++x) {
          int const a = (*g)[j][x], b = (*g)[j][x + 1], c = (*g)[j + 1][x + 1], d = (*g)[j + 1][x];
          T.emplace_back(a, b, c);
          T.emplace_back(a, c, d);
        }
    F.resize(static_cast<int>(T.size()), 3);
    for (size_t i = 0; i < T.size(); ++i) F.row(static_cast<int>(i)) = T[i].transpose();
    uv.resize(static_cast<int>(P.size()), 2);
    for (size_t i = 0; i < P.size(); ++i) uv.row(static_cast<int>(i)) = P[i].transpose();
  }
};

Chart const& chart() {
  static Chart const c;
  return c;
}

// Σ per-face terms of a metric: the energy divided by the power of the UV area it carries.
double faceSum(ChartProblem const& p, MatrixX2d const& uv, ParamMetric m) {
  EnergyOptions o;
  o.stretch_fraction = 1;
  EnergyTerms t;
  chartEnergy(p, uv, m, o, nullptr, &t);
  if (m == ParamMetric::kLinear) return t.signal / (t.uv_area * t.uv_area);
  if (m == ParamMetric::kConstant) return t.signal / t.uv_area;
  return t.stretch / t.uv_area;
}

// Every level: about 1/ratio of the previous one's vertices and never below the floor, a subset of
// them, a disk, and an embedding at the UVs.
void expectNestedDisksEmbedded(MatrixX3i const& F, MatrixX2d const& uv, HierarchyOptions const& o,
                               size_t min_levels, char const* what) {
  auto levels = buildChartHierarchy(F, uv, o);
  ASSERT_TRUE(levels.isOk()) << levels.status().toString();
  ASSERT_GE(levels->levels.size(), min_levels) << what;
  EXPECT_EQ(levels->levels[0].F, F);
  for (size_t k = 1; k < levels->levels.size(); ++k) {
    ChartLevel const& fine = levels->levels[k - 1];
    ChartLevel const& coarse = levels->levels[k];
    std::printf("  %s level %zu: %zu vertices, %ld faces\n", what, k, coarse.vertex.size(),
                static_cast<long>(coarse.F.rows()));
    EXPECT_LE(static_cast<double>(coarse.vertex.size()), std::ceil(fine.vertex.size() / o.ratio));
    EXPECT_GE(static_cast<int>(coarse.vertex.size()), o.coarsest_vertices);
    EXPECT_TRUE(std::is_sorted(coarse.vertex.begin(), coarse.vertex.end()));
    EXPECT_TRUE(std::includes(fine.vertex.begin(), fine.vertex.end(), coarse.vertex.begin(),
                              coarse.vertex.end()));
    int const nv = static_cast<int>(coarse.vertex.size());
    auto loop = checkDiskTopology(coarse.F, nv);  // also: every vertex is used
    ASSERT_TRUE(loop.isOk()) << what << " level " << k << ": " << loop.status().toString();
    EmbeddingCheck const e = checkEmbedding(coarse.F, levelUv(uv, coarse), *loop);
    EXPECT_TRUE(e.valid) << what << " level " << k << ": " << e.non_positive_faces << " flipped, "
                         << e.boundary_intersections << " boundary crossings";
  }
}

TEST(ChartHierarchy, LevelsAreNestedDisksEmbeddedAtTheUvs) {
  Chart const& c = chart();
  expectNestedDisksEmbedded(c.problem.F, c.uv, deep(), 3, "nefertiti-high");
}

// Collapses along one side of a narrow slit would cut across the other side (the new boundary edge
// of a reflex corner lies outside the chart) unless the build checks for it.
TEST(ChartHierarchy, CollapsesOnTheOutlineNeverMakeItCrossItself) {
  SlitChart const slit(120, 60, 0.08, 0.04);  // 28,800 faces
  HierarchyOptions o;
  o.coarsest_vertices = 30;
  expectNestedDisksEmbedded(slit.F, slit.uv, o, 4, "slit");
}

TEST(ChartHierarchy, RestrictedTensorsGiveTheChartsEnergiesAtTheUvsAndUnderAffineMaps) {
  Chart const& c = chart();
  auto levels = buildChartHierarchy(c.problem.F, c.uv, deep());
  ASSERT_TRUE(levels.isOk());
  ASSERT_GE(levels->levels.size(), 3u);
  Eigen::Matrix2d A;  // a shear, a non-uniform scale and a rotation (det > 0)
  A << 1.7, 0.6, -0.4, 0.8;
  for (size_t k = 1; k < levels->levels.size(); ++k) {
    ChartLevel const& level = levels->levels[k];
    ChartProblem const coarse = restrictProblem(c.problem, c.uv, level);
    ASSERT_TRUE(validateChartProblem(coarse, ParamMetric::kLinear).isOk());
    ASSERT_TRUE(validateChartProblem(coarse, ParamMetric::kConstant).isOk());
    MatrixX2d const cuv = levelUv(c.uv, level);
    MatrixX2d const fine_mapped = c.uv * A.transpose();
    MatrixX2d const coarse_mapped = cuv * A.transpose();
    for (ParamMetric m : {ParamMetric::kLinear, ParamMetric::kConstant, ParamMetric::kStretch}) {
      double const f0 = faceSum(c.problem, c.uv, m), c0 = faceSum(coarse, cuv, m);
      double const f1 = faceSum(c.problem, fine_mapped, m), c1 = faceSum(coarse, coarse_mapped, m);
      EXPECT_NEAR(c0 / f0, 1, 1e-9) << "level " << k << " " << paramMetricName(m);
      EXPECT_NEAR(c1 / f1, 1, 1e-9) << "level " << k << " " << paramMetricName(m) << " mapped";
      // The map changes the energies, so the second check is not the first one again.
      EXPECT_GT(std::abs(f1 / f0 - 1), 0.05) << paramMetricName(m);
    }
  }
}

// Whether q is inside the closed polygon loop (vertex rows of p), by the crossing rule.
bool insidePolygon(MatrixX2d const& p, std::vector<int> const& loop, Eigen::RowVector2d const& q) {
  bool in = false;
  for (size_t i = 0, j = loop.size() - 1; i < loop.size(); j = i++) {
    Eigen::RowVector2d const a = p.row(loop[i]), b = p.row(loop[j]);
    if ((a.y() > q.y()) != (b.y() > q.y()) &&
        q.x() < a.x() + (q.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y()))
      in = !in;
  }
  return in;
}

// Every vertex a level adds inside the coarser level's outline gets back its place exactly, under
// an affine map too; the others (outside, where the outline was collapsed) are clamped onto it. The
// result is an embedding again.
TEST(ChartHierarchy, ProlongationReproducesTheUvsAndAffineMapsOfThem) {
  Chart const& c = chart();
  auto h = buildChartHierarchy(c.problem.F, c.uv, deep());
  ASSERT_TRUE(h.isOk());
  ASSERT_GE(h->levels.size(), 3u);
  Eigen::Matrix2d A;
  A << 0.3, -1.1, 0.9, 0.5;
  Eigen::RowVector2d const t(2.5, -1);
  double const extent = (c.uv.colwise().maxCoeff() - c.uv.colwise().minCoeff()).norm();
  for (size_t k = 1; k < h->levels.size(); ++k) {
    ChartLevel const& fine = h->levels[k - 1];
    ChartLevel const& coarse = h->levels[k];
    MatrixX2d const coarse_uv = levelUv(c.uv, coarse), fine_uv = levelUv(c.uv, fine);
    auto coarse_loop = checkDiskTopology(coarse.F, static_cast<int>(coarse.vertex.size()));
    auto fine_loop = checkDiskTopology(fine.F, static_cast<int>(fine.vertex.size()));
    ASSERT_TRUE(coarse_loop.isOk() && fine_loop.isOk());
    for (bool mapped : {false, true}) {
      MatrixX2d in = coarse_uv, expected = fine_uv;
      if (mapped) {
        in = (in * A.transpose()).rowwise() + t;
        expected = (expected * A.transpose()).rowwise() + t;
      }
      MatrixX2d const out = prolongate(*h, static_cast<int>(k), in);
      int kept = 0, inside = 0, outside = 0;
      for (int i = 0; i < out.rows(); ++i) {
        double const d = (out.row(i) - expected.row(i)).norm();
        if (fine.coarse_vertex[i] >= 0) {
          ++kept;
          EXPECT_EQ(d, 0) << "a kept vertex moved";
        } else if (insidePolygon(coarse_uv, *coarse_loop, fine_uv.row(i))) {
          ++inside;
          EXPECT_LE(d, 1e-12 * extent) << "level " << k << " vertex " << i;
        } else {
          ++outside;
          EXPECT_LE(d, 0.02 * extent) << "level " << k << " vertex " << i;
        }
      }
      std::printf(
          "  level %zu -> %zu%s: %d kept, %d added inside the coarser outline, %d outside\n", k,
          k - 1, mapped ? " (mapped)" : "", kept, inside, outside);
      EXPECT_EQ(kept, static_cast<int>(coarse.vertex.size()));
      EXPECT_GT(inside, 10 * outside);
      EXPECT_TRUE(checkEmbedding(fine.F, out, *fine_loop).valid) << "level " << k;
    }
  }
}

TEST(ChartHierarchy, BuildStopsWhenAskedAndIsDeterministic) {
  Chart const& c = chart();
  int asked = 0;
  auto stopped = buildChartHierarchy(c.problem.F, c.uv, HierarchyOptions{}, [&] {
    ++asked;
    return false;
  });
  ASSERT_FALSE(stopped.isOk());
  EXPECT_EQ(stopped.status().code(), StatusCode::kCancelled);
  EXPECT_EQ(asked, 1);
  auto a = buildChartHierarchy(c.problem.F, c.uv, HierarchyOptions{});
  auto b = buildChartHierarchy(c.problem.F, c.uv, HierarchyOptions{});
  ASSERT_TRUE(a.isOk() && b.isOk());
  ASSERT_EQ(a->levels.size(), b->levels.size());
  for (size_t k = 0; k < a->levels.size(); ++k) {
    EXPECT_EQ(a->levels[k].F, b->levels[k].F);
    EXPECT_EQ(a->levels[k].vertex, b->levels[k].vertex);
  }
  for (size_t k = 0; k + 1 < a->levels.size(); ++k) {
    EXPECT_EQ(a->levels[k].coarse_face, b->levels[k].coarse_face);
    EXPECT_EQ(a->levels[k].coarse_vertex, b->levels[k].coarse_vertex);
    for (size_t i = 0; i < a->levels[k].coarse_bary.size(); ++i)
      EXPECT_EQ(a->levels[k].coarse_bary[i], b->levels[k].coarse_bary[i]);
  }
}

TEST(ChartHierarchy, AChartTooSmallToCoarsenIsItsOwnOnlyLevel) {
  ChartProblem const p = loadChartProblem("mushroom-low.glb");  // 934 faces
  MatrixX2d const uv = tutteEmbedding(p.F, p.V).value();
  HierarchyOptions o;
  o.coarsest_vertices = 300;
  auto levels = buildChartHierarchy(p.F, uv, o);
  ASSERT_TRUE(levels.isOk());
  EXPECT_EQ(levels->levels.size(), 1u);
}

}  // namespace
}  // namespace sigparam
