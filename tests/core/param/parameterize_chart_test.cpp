// The one-chart pipeline: the §4.2 optimum on a square, validity and energy decrease on the bundled
// charts for all three metrics, repair of degenerate starts, multilevel vs single level, cancellation,
// determinism.
#include "sigparam/param/parameterize_chart.h"

#include <gtest/gtest.h>

#include <cstring>

#include "core/param/param_test_support.h"
#include "sigparam/param/embedding.h"

namespace sigparam {
namespace {

using param_test::loadChartProblem;

// Planar grid over [0,1]² with n×n cells; X is the world-xy edge matrix (an isometric frame of a
// planar face), so tensors can be written directly in world x, y.
ChartProblem squareGrid(int n) {
  int const nv = (n + 1) * (n + 1);
  MatrixX3d V(nv, 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) V.row(j * (n + 1) + i) << double(i) / n, double(j) / n, 0;
  MatrixX3i F(2 * n * n, 3);
  int f = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      int const a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      // Alternate the diagonal so the triangulation has no preferred diagonal direction.
      if ((i + j) % 2 == 0) {
        F.row(f++) << a, b, d;
        F.row(f++) << a, d, c;
      } else {
        F.row(f++) << a, b, c;
        F.row(f++) << b, d, c;
      }
    }
  ChartProblem p;
  p.F = F;
  p.V = V;
  for (int k = 0; k < F.rows(); ++k) {
    Eigen::Matrix2d X;
    X.col(0) = (V.row(F(k, 1)) - V.row(F(k, 0))).head<2>().transpose();
    X.col(1) = (V.row(F(k, 2)) - V.row(F(k, 0))).head<2>().transpose();
    p.X.push_back(X);
    p.area.push_back(0.5 * X.determinant());
  }
  return p;
}

// Lengths of the images of the square's x and y sides under the least-squares affine fit of the UVs.
std::pair<double, double> sideLengths(ChartProblem const& p, MatrixX2d const& uv) {
  Eigen::MatrixXd A(p.V.rows(), 3);
  A << p.V.leftCols(2), Eigen::VectorXd::Ones(p.V.rows());
  Eigen::MatrixXd const M = A.colPivHouseholderQr().solve(Eigen::MatrixXd(uv));  // 3 by 2
  Eigen::Vector2d const ex = M.row(0).transpose(), ey = M.row(1).transpose();
  return {ex.norm(), ey.norm()};
}

// g = A·x² + B·y², A = 1, B = 0.25 on an n×n grid: Hessian diag(2A, 2B), H̃_f = area_f·h·hᵀ with
// h = [2A, 0, 2B]. Paper §4.2 / docs/ARCHITECTURE.md "The metric": the optimum maps the square to a
// rectangle with width/height = w² = |A/B|^(1/2) = 2. Nothing is fixed; the boundary is free.
// Returns width/height of the linear metric's result under `o`.
double nadlerAspectRatio(int n, ParamOptions o, char const* label) {
  ChartProblem p = squareGrid(n);
  Eigen::Vector3d const h(2.0, 0.0, 0.5);
  for (double a : p.area) p.htilde.push_back(a * h * h.transpose());
  o.metric = ParamMetric::kLinear;
  o.stretch_fraction = 1e-3;  // shifts the optimum by ~λ relative (computed in closed form): 0.1%
  auto r = parameterizeChart(p, o);
  EXPECT_TRUE(r.isOk()) << r.status().toString();
  if (!r) return 0;
  auto [wx, wy] = sideLengths(p, r->uv);
  std::printf("  linear metric on the square%s: width/height = %.5f (expected 2)\n", label, wx / wy);
  // The map is (close to) affine: the fit explains the UVs.
  EXPECT_LT(r->energy, r->stretch_optimum_energy);
  EXPECT_TRUE(checkEmbedding(p.F, r->uv, checkDiskTopology(p.F, p.V.rows()).value()).valid);
  return wx / wy;
}

TEST(ParameterizeChart, LinearMetricReproducesNadlerAspectRatioOnSquare) {
  EXPECT_NEAR(nadlerAspectRatio(16, ParamOptions{}, ""), 2.0, 0.04);
}

// The number of descents a parameterization ran: one progress share each (the stretch stage, the
// λ continuation's levels, the hierarchy's finer levels).
int descents(ChartProblem const& p, ParamOptions const& o) {
  std::vector<double> fractions;
  auto r = parameterizeChart(p, o, [&](Progress const& pr) {
    if (pr.energy != 0 && (fractions.empty() || fractions.back() != pr.fraction))
      fractions.push_back(pr.fraction);
    return true;
  });
  EXPECT_TRUE(r.isOk());
  return static_cast<int>(fractions.size());
}

// The same on the multiresolution hierarchy (chart_hierarchy.h): its coarse levels carry the same
// constant Hessian, so the optimum is the same rectangle.
TEST(ParameterizeChart, HierarchyReproducesNadlerAspectRatioOnSquare) {
  ParamOptions o;
  o.hierarchy_min_faces = 1;
  o.hierarchy.coarsest_vertices = 30;
  EXPECT_NEAR(nadlerAspectRatio(24, o, ", hierarchy"), 2.0, 0.04);
  ChartProblem p = squareGrid(24);
  Eigen::Vector3d const h(2.0, 0.0, 0.5);
  for (double a : p.area) p.htilde.push_back(a * h * h.transpose());
  // Stretch, three λ on the coarsest level, two finer levels (625 → 157 → 40 vertices).
  EXPECT_EQ(descents(p, o), 6);
  o.hierarchy_min_faces = 0;
  EXPECT_EQ(descents(p, o), 4);
}

TEST(ParameterizeChart, ConstantAndStretchMetricsGiveSquareForIsotropicData) {
  ChartProblem p = squareGrid(16);
  // Two channels g1 = a·x + b·y, g2 = −b·x + a·y: IMT_f = area·(a² + b²)·I (isotropic).
  double const a = 0.8, b = 0.3;
  for (double ar : p.area) p.imt.push_back(ar * (a * a + b * b) * Eigen::Matrix2d::Identity());
  for (ParamMetric m : {ParamMetric::kConstant, ParamMetric::kStretch}) {
    ParamOptions o;
    o.metric = m;
    o.stretch_fraction = 1e-3;
    auto r = parameterizeChart(p, o);
    ASSERT_TRUE(r.isOk()) << r.status().toString();
    auto [wx, wy] = sideLengths(p, r->uv);
    std::printf("  %s metric on the square: width/height = %.5f (expected 1)\n", paramMetricName(m),
                wx / wy);
    EXPECT_NEAR(wx / wy, 1.0, 0.02) << paramMetricName(m);
  }
}

struct Case {
  char const* model;
  ParamMetric metric;
};

class BundledChart : public ::testing::TestWithParam<Case> {};

TEST_P(BundledChart, OptimizedEmbeddingIsValidAndLowersTheEnergy) {
  Case const c = GetParam();
  ChartProblem const p = loadChartProblem(c.model);
  ParamOptions o;
  o.metric = c.metric;
  auto r = parameterizeChart(p, o);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  auto loop = checkDiskTopology(p.F, static_cast<int>(p.V.rows()));
  EmbeddingCheck const chk = checkEmbedding(p.F, r->uv, *loop);
  EXPECT_TRUE(chk.valid) << chk.non_positive_faces << " bad faces, " << chk.boundary_intersections
                         << " boundary intersections";
  EXPECT_LE(r->energy, r->initial_energy);
  EXPECT_LE(r->energy, r->stretch_optimum_energy * (1 + 1e-12));
  // The objective starts at 1 + λ at the stretch optimum.
  if (c.metric != ParamMetric::kStretch) {
    EXPECT_LE(r->objective, 1 + defaultStretchFraction(c.metric));
  }
  // Reported numbers are consistent with chartEnergy.
  EXPECT_NEAR(r->energy, chartMetricEnergy(p, r->uv, c.metric), 1e-9 * r->energy);
  EXPECT_NEAR(r->objective, chartEnergy(p, r->uv, c.metric, r->energy_options),
              1e-9 * r->objective);
  // Normalized scale: Σ areaUV = Σ area3D.
  double a3 = 0;
  for (double a : p.area) a3 += a;
  EnergyTerms t;
  chartEnergy(p, r->uv, c.metric, r->energy_options, nullptr, &t);
  EXPECT_NEAR(t.uv_area, a3, 1e-9 * a3);
  RecordProperty("energy_ratio", std::to_string(r->energy / r->initial_energy));
  std::printf("  %s %s: initial %.6g stretch-opt %.6g final %.6g stretch %.6g iters %d\n", c.model,
              paramMetricName(c.metric), r->initial_energy, r->stretch_optimum_energy, r->energy,
              r->stretch_energy, r->iterations);
}

INSTANTIATE_TEST_SUITE_P(
    Param, BundledChart,
    ::testing::Values(Case{"mushroom-low.glb", ParamMetric::kStretch},
                      Case{"mushroom-low.glb", ParamMetric::kConstant},
                      Case{"mushroom-low.glb", ParamMetric::kLinear},
                      Case{"nefertiti-low.glb", ParamMetric::kStretch},
                      Case{"nefertiti-low.glb", ParamMetric::kConstant},
                      Case{"nefertiti-low.glb", ParamMetric::kLinear},
                      Case{"lion-head-low.glb", ParamMetric::kStretch},
                      Case{"lion-head-low.glb", ParamMetric::kConstant},
                      Case{"lion-head-low.glb", ParamMetric::kLinear}),
    [](auto const& info) {
      std::string s = std::string(info.param.model).substr(0, std::strlen(info.param.model) - 8);
      for (char& ch : s)
        if (ch == '-') ch = '_';
      return s + "_" + paramMetricName(info.param.metric);
    });

TEST(ParameterizeChart, CollinearStartFallsBackToTutte) {
  ChartProblem const p = loadChartProblem("nefertiti-low.glb");
  ParamOptions o;
  o.initial_uv.setZero(p.V.rows(), 2);
  o.initial_uv.col(0) = p.V.col(0);  // every triangle has zero area
  auto r = parameterizeChart(p, o);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_TRUE(r->used_fallback);
  EXPECT_TRUE(checkEmbedding(p.F, r->uv, checkDiskTopology(p.F, p.V.rows()).value()).valid);
}

TEST(ParameterizeChart, FlippedStartFallsBackToTutte) {
  ChartProblem const p = loadChartProblem("mushroom-low.glb");
  MatrixX2d uv = tutteEmbedding(p.F, p.V).value();
  for (int v = 0; v < uv.rows(); v += 2) uv(v, 0) = -uv(v, 0);  // many triangles flip
  auto loop = checkDiskTopology(p.F, p.V.rows()).value();
  ASSERT_GT(checkEmbedding(p.F, uv, loop).non_positive_faces, 10);
  ParamOptions o;
  o.initial_uv = uv;
  auto r = parameterizeChart(p, o);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_TRUE(r->used_fallback);
  EXPECT_TRUE(checkEmbedding(p.F, r->uv, loop).valid);
  // A valid start is used as given.
  ParamOptions o2;
  o2.initial_uv = tutteEmbedding(p.F, p.V).value();
  auto r2 = parameterizeChart(p, o2);
  ASSERT_TRUE(r2.isOk());
  EXPECT_FALSE(r2->used_fallback);
}

TEST(ParameterizeChart, RejectsNonDiskAndBadInput) {
  param_test::SimpleMesh holed =
      param_test::removeInteriorFace(param_test::loadGlb(param_test::dataPath("nefertiti-low.glb")));
  ChartProblem p = makeChartProblem(holed.F, holed.V);
  auto r = parameterizeChart(p, ParamOptions{.metric = ParamMetric::kStretch});
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  ChartProblem q = loadChartProblem("nefertiti-low.glb");
  q.htilde.pop_back();
  auto r2 = parameterizeChart(q, ParamOptions{});
  ASSERT_FALSE(r2.isOk());
  EXPECT_EQ(r2.status().code(), StatusCode::kInvalidArgument);
  ParamOptions o;
  o.metric = ParamMetric::kStretch;  // stretch does not need htilde
  EXPECT_TRUE(parameterizeChart(q, o).isOk());
}

// Multilevel (λ continuation) must reach an objective no higher than the single-level descent from the
// same stretch optimum (same normalization, so the objectives are comparable).
TEST(ParameterizeChart, MultilevelReachesNoHigherEnergyThanSingleLevel) {
  for (char const* model : {"mushroom-low.glb", "nefertiti-low.glb"}) {
    for (ParamMetric m : {ParamMetric::kLinear, ParamMetric::kConstant}) {
      ChartProblem const p = loadChartProblem(model);
      ParamOptions o;
      o.metric = m;
      o.multilevel = false;
      auto single = parameterizeChart(p, o);
      o.multilevel = true;
      auto multi = parameterizeChart(p, o);
      ASSERT_TRUE(single.isOk() && multi.isOk());
      std::printf("  %s %s: single-level objective %.8f (E %.6g), multilevel %.8f (E %.6g)\n", model,
                  paramMetricName(m), single->objective, single->energy, multi->objective,
                  multi->energy);
      EXPECT_LE(multi->objective, single->objective * (1 + 1e-5)) << model << " " << paramMetricName(m);
    }
  }
}

TEST(ParameterizeChart, ReportsProgressAndCancelsPromptly) {
  ChartProblem const p = loadChartProblem("mushroom-low.glb");
  int calls = 0;
  auto r = parameterizeChart(p, ParamOptions{}, [&](Progress const& pr) {
    EXPECT_EQ(pr.stage, "param");
    EXPECT_EQ(pr.iteration, calls + 1);
    EXPECT_TRUE(std::isfinite(pr.energy));
    return ++calls < 5;
  });
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
  EXPECT_EQ(calls, 5);
}

TEST(ParameterizeChart, IsDeterministic) {
  ChartProblem const p = loadChartProblem("nefertiti-low.glb");
  auto a = parameterizeChart(p, ParamOptions{});
  auto b = parameterizeChart(p, ParamOptions{});
  ASSERT_TRUE(a.isOk() && b.isOk());
  ASSERT_EQ(a->uv.size(), b->uv.size());
  EXPECT_EQ(std::memcmp(a->uv.data(), b->uv.data(), sizeof(double) * a->uv.size()), 0);
  EXPECT_EQ(a->iterations, b->iterations);
}

}  // namespace
}  // namespace sigparam

namespace sigparam {
namespace {

// Paper §6: without a fraction of stretch, faces where the signal is flat (H̃ = 0) collapse; with the
// default fraction they keep a reasonable share of the texture.
TEST(ParameterizeChart, StretchFractionKeepsFlatSignalRegionsFromDegenerating) {
  ChartProblem p = loadChartProblem("nefertiti-low.glb");
  double mean_x = p.V.col(0).mean();
  std::vector<char> flat(p.F.rows(), 0);
  for (int f = 0; f < p.F.rows(); ++f) {
    double const cx = (p.V(p.F(f, 0), 0) + p.V(p.F(f, 1), 0) + p.V(p.F(f, 2), 0)) / 3;
    if (cx < mean_x) {
      flat[f] = 1;
      p.htilde[f].setZero();
    }
  }
  auto minFlatDensity = [&](MatrixX2d const& uv) {
    // (areaUV / area3D) of the worst flat face relative to the chart's mean (uv normalized to Σ area3D).
    double mn = 1e300;
    for (int f = 0; f < p.F.rows(); ++f) {
      if (!flat[f]) continue;
      Eigen::Matrix2d U;
      U.col(0) = (uv.row(p.F(f, 1)) - uv.row(p.F(f, 0))).transpose();
      U.col(1) = (uv.row(p.F(f, 2)) - uv.row(p.F(f, 0))).transpose();
      mn = std::min(mn, 0.5 * U.determinant() / p.area[f]);
    }
    return mn;
  };
  ParamOptions o;  // default stretch_fraction
  auto with = parameterizeChart(p, o);
  o.stretch_fraction = 0;
  auto without = parameterizeChart(p, o);
  ASSERT_TRUE(with.isOk() && without.isOk());
  double const d_with = minFlatDensity(with->uv), d_without = minFlatDensity(without->uv);
  std::printf("  min flat-face texel density: lambda=%.3g: %.4g, lambda=0: %.4g\n",
              defaultStretchFraction(ParamMetric::kLinear), d_with, d_without);
  EXPECT_GT(d_with, 0.1);
  EXPECT_LT(d_without, 1e-3);
  EXPECT_LT(with->energy, with->stretch_optimum_energy);  // the signal still drives the result
}

}  // namespace
}  // namespace sigparam

namespace sigparam {
namespace {

// On a chart large enough for the hierarchy (nefertiti-high, 8,992 faces), coarse to fine ends at an
// objective within 2 % of the flat descent's (the same normalization), for both signal metrics.
TEST(ParameterizeChart, HierarchyReachesTheFlatObjectiveOnALargeChart) {
  ChartProblem const p = loadChartProblem("nefertiti-high.glb");
  for (ParamMetric m : {ParamMetric::kLinear, ParamMetric::kConstant}) {
    ParamOptions o;
    o.metric = m;
    o.hierarchy_min_faces = 0;
    auto flat = parameterizeChart(p, o);
    o.hierarchy_min_faces = 4000;
    auto multi = parameterizeChart(p, o);
    ASSERT_TRUE(flat.isOk() && multi.isOk());
    std::printf("  %s: flat objective %.6f in %d iterations, hierarchy %.6f in %d (all levels)\n",
                paramMetricName(m), flat->objective, flat->iterations, multi->objective,
                multi->iterations);
    EXPECT_LE(multi->objective, flat->objective * 1.02) << paramMetricName(m);
    ParamOptions flat_options = o;
    flat_options.hierarchy_min_faces = 0;
    EXPECT_GT(descents(p, o), descents(p, flat_options)) << "the hierarchy did not run";
    EXPECT_TRUE(checkEmbedding(p.F, multi->uv, checkDiskTopology(p.F, p.V.rows()).value()).valid);
  }
}

TEST(ParameterizeChart, HierarchyReportsMonotoneProgressCancelsAndIsDeterministic) {
  ChartProblem const p = loadChartProblem("nefertiti-high.glb");
  ParamOptions o;
  o.hierarchy_min_faces = 4000;
  double last = 0;
  int calls = 0;
  std::vector<double> fractions;
  auto a = parameterizeChart(p, o, [&](Progress const& pr) {
    EXPECT_GE(pr.fraction, last);
    EXPECT_LT(pr.fraction, 1);
    if (pr.fraction != last || fractions.empty()) fractions.push_back(pr.fraction);
    last = pr.fraction;
    ++calls;
    return true;
  });
  ASSERT_TRUE(a.isOk());
  // One share per descent: stretch, the coarsest level's three λ, each finer level.
  EXPECT_GE(fractions.size(), 5u);
  EXPECT_GE(last, 0.75);
  auto b = parameterizeChart(p, o);
  ASSERT_TRUE(b.isOk());
  EXPECT_EQ(std::memcmp(a->uv.data(), b->uv.data(), sizeof(double) * a->uv.size()), 0);
  // A cancel at any point of the run: in the stretch stage, on the coarsest level, on the chart.
  for (int stop_at : {calls / 10, calls / 3, calls / 2, calls - 2}) {
    int n = 0;
    auto r = parameterizeChart(p, o, [&](Progress const&) { return ++n < stop_at; });
    ASSERT_FALSE(r.isOk());
    EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
    EXPECT_EQ(n, stop_at);
  }
  // And where no descent runs (energy 0: the hierarchy's build and the steps between its levels):
  // the first such call, and the last.
  std::vector<int> between;
  int n = 0;
  ASSERT_TRUE(parameterizeChart(p, o, [&](Progress const& pr) {
                ++n;
                if (pr.energy == 0) between.push_back(n);
                return true;
              }).isOk());
  ASSERT_GE(between.size(), 3u);  // the build, the coarse level's restriction, a prolongation
  for (int stop_at : {between.front(), between.back()}) {
    int m = 0;
    auto r = parameterizeChart(p, o, [&](Progress const&) { return ++m < stop_at; });
    ASSERT_FALSE(r.isOk());
    EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
    EXPECT_EQ(m, stop_at);
  }
}

}  // namespace
}  // namespace sigparam
