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

namespace sigparam {
namespace {

using param_test::loadChartProblem;

// nefertiti-high (8,992 faces, a disk) with the analytic quadratic signal's tensors, and its Tutte
// embedding.
struct Chart {
  ChartProblem problem = loadChartProblem("nefertiti-high.glb");
  MatrixX2d uv = tutteEmbedding(problem.F, problem.V).value();
};

Chart const& chart() {
  static Chart const c;
  return c;
}

MatrixX2d restrictUv(MatrixX2d const& uv, ChartLevel const& level) {
  MatrixX2d out(static_cast<int>(level.vertex.size()), 2);
  for (int i = 0; i < out.rows(); ++i) out.row(i) = uv.row(level.vertex[i]);
  return out;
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

TEST(ChartHierarchy, LevelsAreNestedDisksEmbeddedAtTheUvs) {
  Chart const& c = chart();
  HierarchyOptions o;
  o.coarsest_vertices = 100;
  auto levels = buildChartHierarchy(c.problem.F, c.uv, o);
  ASSERT_TRUE(levels.isOk()) << levels.status().toString();
  ASSERT_GE(levels->levels.size(), 3u);
  EXPECT_EQ(levels->levels[0].F, c.problem.F);
  for (size_t k = 1; k < levels->levels.size(); ++k) {
    ChartLevel const& fine = levels->levels[k - 1];
    ChartLevel const& coarse = levels->levels[k];
    std::printf("  level %zu: %zu vertices, %ld faces\n", k, coarse.vertex.size(),
                static_cast<long>(coarse.F.rows()));
    // About 1/ratio of the vertices, never below the floor.
    EXPECT_LE(static_cast<double>(coarse.vertex.size()), std::ceil(fine.vertex.size() / o.ratio));
    EXPECT_GE(static_cast<int>(coarse.vertex.size()), o.coarsest_vertices);
    EXPECT_TRUE(std::is_sorted(coarse.vertex.begin(), coarse.vertex.end()));
    EXPECT_TRUE(std::includes(fine.vertex.begin(), fine.vertex.end(), coarse.vertex.begin(),
                              coarse.vertex.end()));
    int const nv = static_cast<int>(coarse.vertex.size());
    auto loop = checkDiskTopology(coarse.F, nv);  // also: every vertex is used
    ASSERT_TRUE(loop.isOk()) << "level " << k << ": " << loop.status().toString();
    EmbeddingCheck const e = checkEmbedding(coarse.F, restrictUv(c.uv, coarse), *loop);
    EXPECT_TRUE(e.valid) << "level " << k << ": " << e.non_positive_faces << " flipped, "
                         << e.boundary_intersections << " boundary crossings";
  }
}

TEST(ChartHierarchy, RestrictedTensorsGiveTheChartsEnergiesAtTheUvsAndUnderAffineMaps) {
  Chart const& c = chart();
  auto levels = buildChartHierarchy(c.problem.F, c.uv, HierarchyOptions{});
  ASSERT_TRUE(levels.isOk());
  ASSERT_GE(levels->levels.size(), 2u);
  Eigen::Matrix2d A;  // a shear, a non-uniform scale and a rotation (det > 0)
  A << 1.7, 0.6, -0.4, 0.8;
  for (size_t k = 1; k < levels->levels.size(); ++k) {
    ChartLevel const& level = levels->levels[k];
    ChartProblem const coarse = restrictProblem(c.problem, c.uv, level);
    ASSERT_TRUE(validateChartProblem(coarse, ParamMetric::kLinear).isOk());
    ASSERT_TRUE(validateChartProblem(coarse, ParamMetric::kConstant).isOk());
    MatrixX2d const cuv = restrictUv(c.uv, level);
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

TEST(ChartHierarchy, ProlongationReproducesTheUvsAndAffineMapsOfThem) {
  Chart const& c = chart();
  auto h = buildChartHierarchy(c.problem.F, c.uv, HierarchyOptions{});
  ASSERT_TRUE(h.isOk());
  ASSERT_GE(h->levels.size(), 2u);
  Eigen::Matrix2d A;
  A << 0.3, -1.1, 0.9, 0.5;
  Eigen::RowVector2d const t(2.5, -1);
  double const extent = (c.uv.colwise().maxCoeff() - c.uv.colwise().minCoeff()).norm();
  for (size_t k = 1; k < h->levels.size(); ++k) {
    ChartLevel const& fine = h->levels[k - 1];
    ChartLevel const& coarse = h->levels[k];
    for (bool mapped : {false, true}) {
      MatrixX2d in = restrictUv(c.uv, coarse), expected = restrictUv(c.uv, fine);
      if (mapped) {
        in = (in * A.transpose()).rowwise() + t;
        expected = (expected * A.transpose()).rowwise() + t;
      }
      MatrixX2d const out = prolongate(*h, static_cast<int>(k), in);
      int kept = 0, added = 0, exact = 0;
      double worst = 0;
      for (int i = 0; i < out.rows(); ++i) {
        double const d = (out.row(i) - expected.row(i)).norm();
        if (fine.coarse_vertex[i] >= 0) {
          ++kept;
          EXPECT_EQ(d, 0) << "a kept vertex moved";
          continue;
        }
        ++added;
        exact += d <= 1e-12 * extent;
        worst = std::max(worst, d);
      }
      std::printf("  level %zu -> %zu%s: %d kept, %d added, %d of them exact, worst %.3g\n", k,
                  k - 1, mapped ? " (mapped)" : "", kept, added, exact, worst);
      EXPECT_EQ(kept, static_cast<int>(coarse.vertex.size()));
      // Only the vertices outside the coarser outline (its collapses on the boundary) are clamped
      // onto it, and the result is an embedding again.
      EXPECT_GE(exact, 0.98 * added);
      EXPECT_LT(worst, 0.01 * extent);
      auto loop = checkDiskTopology(fine.F, static_cast<int>(fine.vertex.size()));
      ASSERT_TRUE(loop.isOk());
      EXPECT_TRUE(checkEmbedding(fine.F, out, *loop).valid) << "level " << k;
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
