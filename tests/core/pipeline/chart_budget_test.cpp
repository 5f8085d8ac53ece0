// BakeOptions::chart_count "budget": fewer automatic charts where their gutters eat a small texture,
// chosen by the predicted SAE at the bake's size; the default count where it is predicted best.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <limits>
#include <string>

#include "pipeline_inputs.h"
#include "sigparam/pipeline/bake.h"

namespace sigparam {
namespace {

BakeOptions options(int size, std::string const& chart_count) {
  BakeOptions o;
  o.size = size;
  o.bits = 16;
  o.normal_space = "object";
  o.chart_count = chart_count;
  o.preview = false;
  return o;
}

nlohmann::json reportOf(BakeOutputs const& out) { return nlohmann::json::parse(*out.find("report.json")); }

// lion-head at 64²: 86 charts leave a third of the texture to the charts (a fifth with footprint
// gutters); the budget picks fewer,
// with a higher utilization and a lower measured SAE. Every try is listed, the default's first, and
// the chosen one has the lowest prediction of them.
// Point texels: with least squares (the default at 64²) the 21 charts measure 1.5 % above the 86
// (docs/RESULTS.md "Bilinear gutters").
TEST(ChartBudget, FewerChartsWhereTheGuttersEatASmallTexture) {
  BakeOptions o = options(64, "fixed");
  o.texels = "point";
  Result<BakeOutputs> fixed = bake(testing::bundledPair("lion-head"), o, {});
  o.chart_count = "budget";
  Result<BakeOutputs> budget = bake(testing::bundledPair("lion-head"), o, {});
  ASSERT_TRUE(fixed.isOk() && budget.isOk());
  nlohmann::json const f = reportOf(*fixed), b = reportOf(*budget);
  EXPECT_FALSE(f.contains("chart_budget"));
  EXPECT_LT(b["charts"].get<int>(), f["charts"].get<int>());
  EXPECT_GT(b["utilization"].get<double>(), f["utilization"].get<double>() + 0.05);
  // 0.0632 against 0.0680 (with footprint gutters, which left less of 64² to 86 charts, below 0.9×)
  EXPECT_LT(b["sae"]["measured"].get<double>(), 0.95 * f["sae"]["measured"].get<double>());
  nlohmann::json const& tries = b["chart_budget"];
  ASSERT_GE(tries.size(), 3u) << tries.dump();
  EXPECT_EQ(tries[0]["max_charts"].get<int>(), 64);
  EXPECT_EQ(tries[0]["charts"].get<int>(), f["charts"].get<int>());
  EXPECT_DOUBLE_EQ(tries[0]["predicted"].get<double>(), f["sae"]["predicted"].get<double>());
  int chosen = 0;
  double lowest = std::numeric_limits<double>::infinity();
  for (nlohmann::json const& t : tries) {
    ASSERT_FALSE(t["predicted"].is_null()) << tries.dump();  // every count fits 64²
    lowest = std::min(lowest, t["predicted"].get<double>());
  }
  for (nlohmann::json const& t : tries) {
    if (!t["chosen"].get<bool>()) continue;
    ++chosen;
    EXPECT_EQ(t["charts"].get<int>(), b["charts"].get<int>());
    EXPECT_DOUBLE_EQ(t["predicted"].get<double>(), lowest);
    EXPECT_DOUBLE_EQ(t["predicted"].get<double>(), b["sae"]["predicted"].get<double>());
  }
  EXPECT_EQ(chosen, 1) << tries.dump();
  EXPECT_GT(b["seconds"]["budget"].get<double>(), 0);
}

// Where the default count is predicted best (fandisk at 256², whose borders follow its creases), the
// budget bakes exactly what the fixed count bakes.
TEST(ChartBudget, KeepsTheDefaultWhereItIsPredictedBest) {
  Result<BakeOutputs> fixed = bake(testing::bundledPair("fandisk"), options(256, "fixed"), {});
  Result<BakeOutputs> budget = bake(testing::bundledPair("fandisk"), options(256, "budget"), {});
  ASSERT_TRUE(fixed.isOk() && budget.isOk());
  EXPECT_TRUE(reportOf(*budget)["chart_budget"][0]["chosen"].get<bool>());
  EXPECT_EQ(*fixed->find("result.glb"), *budget->find("result.glb"));
  EXPECT_EQ(*fixed->find("texture.png"), *budget->find("texture.png"));
}

// The bilinear gutter rule (atlas/pack.h; "auto", the default, takes it up to 256²) packs
// lion-head's 86 charts at 128² tighter than footprints two texels apart: a higher utilization and a
// lower SAE, still no overlapping texel and no texel read by two charts (the packer's own
// invariant); report.json names the rule used; an unknown rule is refused.
TEST(GutterRule, BilinearPacksSmallTexturesTighter) {
  BakeOptions o = options(128, "fixed");
  Result<BakeOutputs> automatic = bake(testing::bundledPair("lion-head"), o, {});
  o.gutter_rule = "footprint";
  Result<BakeOutputs> footprint = bake(testing::bundledPair("lion-head"), o, {});
  o.gutter_rule = "bilinear";
  Result<BakeOutputs> bilinear = bake(testing::bundledPair("lion-head"), o, {});
  ASSERT_TRUE(footprint.isOk() && bilinear.isOk());
  nlohmann::json const f = reportOf(*footprint), b = reportOf(*bilinear);
  EXPECT_EQ(b["charts"], f["charts"]);
  EXPECT_GT(b["utilization"].get<double>(), f["utilization"].get<double>() + 0.05);
  EXPECT_LT(b["sae"]["measured"].get<double>(), 0.95 * f["sae"]["measured"].get<double>());
  EXPECT_EQ(b["overlapping_texels"].get<int>(), 0);
  EXPECT_EQ(f["gutter_rule"], "footprint");
  EXPECT_EQ(b["gutter_rule"], "bilinear");
  ASSERT_TRUE(automatic.isOk());
  EXPECT_EQ(*automatic->find("texture.png"), *bilinear->find("texture.png"));
  EXPECT_EQ(reportOf(*automatic)["gutter_rule"], "bilinear");
  o.gutter_rule = "tight";
  Result<BakeOutputs> bad = bake(testing::bundledPair("lion-head"), o, {});
  ASSERT_FALSE(bad.isOk());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
}

// 86 charts cannot be packed into 16² with their gutters; fewer can, and the budget finds them.
TEST(ChartBudget, FitsATextureTheDefaultChartsDoNotFit) {
  Result<BakeOutputs> fixed = bake(testing::bundledPair("lion-head"), options(16, "fixed"), {});
  ASSERT_FALSE(fixed.isOk());
  EXPECT_EQ(fixed.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(fixed.status().message().find("--chart-count budget"), std::string::npos) << fixed.status().toString();
  Result<BakeOutputs> budget = bake(testing::bundledPair("lion-head"), options(16, "budget"), {});
  ASSERT_TRUE(budget.isOk()) << budget.status().toString();
  nlohmann::json const b = reportOf(*budget);
  EXPECT_TRUE(b["chart_budget"][0]["predicted"].is_null());
  EXPECT_TRUE(b["chart_budget"][0].contains("error"));
  EXPECT_EQ(b["overlapping_texels"].get<int>(), 0);
  EXPECT_EQ(b["flipped_triangles"].get<int>(), 0);
}

TEST(ChartBudget, TheSameWhateverTheThreads) {
  BakeOptions o = options(64, "budget");
  o.threads = 1;
  Result<BakeOutputs> one = bake(testing::bundledPair("mushroom"), o, {});
  o.threads = 0;
  Result<BakeOutputs> all = bake(testing::bundledPair("mushroom"), o, {});
  ASSERT_TRUE(one.isOk() && all.isOk());
  EXPECT_EQ(*one->find("result.glb"), *all->find("result.glb"));
  EXPECT_EQ(*one->find("texture.png"), *all->find("texture.png"));
}

// Progress: the budget's tries report stage "budget", the overall fraction never goes back, and a
// cancel during the tries ends the bake.
TEST(ChartBudget, ReportsProgressAndStopsOnCancel) {
  double last = 0;
  bool monotone = true;
  int budget_events = 0;
  Result<BakeOutputs> r = bake(testing::bundledPair("mushroom"), options(64, "budget"), [&](Progress const& p) {
    monotone = monotone && p.overall >= last;
    last = p.overall;
    budget_events += p.stage == "budget";
    return true;
  });
  ASSERT_TRUE(r.isOk());
  EXPECT_TRUE(monotone);
  EXPECT_GT(budget_events, 3);
  int seen = 0;
  Result<BakeOutputs> c = bake(testing::bundledPair("mushroom"), options(64, "budget"),
                               [&](Progress const& p) { return !(p.stage == "budget" && ++seen > 3); });
  ASSERT_FALSE(c.isOk());
  EXPECT_EQ(c.status().code(), StatusCode::kCancelled);
}

TEST(ChartBudget, RefusesWhatItCannotWeigh) {
  auto refused = [](BakeOptions const& o, std::string const& what) {
    Result<BakeOutputs> r = bake(testing::bundledPair("mushroom"), o, {});
    ASSERT_FALSE(r.isOk()) << what;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << what;
    EXPECT_NE(r.status().message().find("chart_count"), std::string::npos) << r.status().toString();
  };
  BakeOptions o = options(64, "budget");
  o.charts = "components";
  refused(o, "components");
  o = options(0, "budget");
  o.target_sae = 0.01;
  refused(o, "target_sae");
  o = options(64, "most");
  refused(o, "unknown");
}

}  // namespace
}  // namespace sigparam
