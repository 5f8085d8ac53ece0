// --texels lsq in a whole bake (BakeOptions::texels): on the bundled models the measured SAE is
// never above the point samples' of the same atlas, and the texture does not depend on the threads.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>

#include "pipeline_inputs.h"
#include "sigparam/pipeline/bake.h"

namespace sigparam {
namespace {

BakeInputs model(std::string const& name) { return testing::bundledPair(name); }

double measured(BakeOutputs const& out) {
  return nlohmann::json::parse(*out.find("report.json"))["sae"]["measured"].get<double>();
}

TEST(LsqTexelsPipeline, NeverWorseThanPointSamplesOnTheBundledModels) {
  for (std::string const name : {"mushroom", "lion-head", "nefertiti"}) {
    BakeOptions o;
    o.size = 128;
    o.bits = 16;
    o.threads = 0;
    o.external_textures = true;  // result.glb then differs only if the atlas does
    o.texels = "point";          // (auto would take lsq at 128²)
    auto point = bake(model(name), o, {});
    o.texels = "lsq";
    auto lsq = bake(model(name), o, {});
    ASSERT_TRUE(point.isOk() && lsq.isOk()) << name;
    EXPECT_EQ(*point->find("result.glb"), *lsq->find("result.glb")) << name << ": the same atlas";
    EXPECT_LE(measured(*lsq), measured(*point)) << name;
    std::printf("%s 128 16-bit: SAE point %.6f, lsq %.6f\n", name.c_str(), measured(*point), measured(*lsq));
  }
}

// texels "auto" (the default) takes least squares up to 256² (kLsqAutoMaxSize) and point samples
// above under uv "optimize", and gutter_rule "auto" bilinear gutters up to 256²
// (kBilinearGutterAutoMaxSize) and footprints above; report.json says which.
TEST(LsqTexelsPipeline, AutoTakesLeastSquaresUpTo256) {
  auto resolved = [](int size) {
    BakeOptions o;
    o.size = size;
    o.preview = false;
    auto out = bake(model("mushroom"), o, {});
    EXPECT_TRUE(out.isOk()) << out.status().toString();
    if (!out.isOk()) return std::string();
    nlohmann::json const r = nlohmann::json::parse(*out->find("report.json"));
    return r["texels"].get<std::string>() + " " + r["gutter_rule"].get<std::string>();
  };
  static_assert(kLsqAutoMaxSize == kBilinearGutterAutoMaxSize);
  EXPECT_EQ(resolved(kLsqAutoMaxSize), "lsq bilinear");
  EXPECT_EQ(resolved(2 * kLsqAutoMaxSize), "point footprint");
}

TEST(LsqTexelsPipeline, TheTextureDoesNotDependOnTheThreads) {
  BakeOptions o;
  o.size = 128;
  o.texels = "lsq";
  o.threads = 1;
  auto one = bake(model("mushroom"), o, {});
  o.threads = 2;
  auto two = bake(model("mushroom"), o, {});
  ASSERT_TRUE(one.isOk() && two.isOk());
  EXPECT_EQ(*one->find("texture.png"), *two->find("texture.png"));
}

TEST(LsqTexelsPipeline, AnUnknownTexelModeIsRefused) {
  BakeOptions o;
  o.texels = "best";
  auto out = bake(model("mushroom"), o, {});
  EXPECT_EQ(out.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(out.status().message().find("options.texels"), std::string::npos);
}

}  // namespace
}  // namespace sigparam
