// The pairing of a target and its signal mesh (BakeOptions::max_distance, report.json `pairing`,
// docs/FORMAT.md §5): a mismatched pair warns, a matched pair does not, the bound is recorded in
// result.glb for eval, and a malformed bound is refused.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "pipeline_inputs.h"
#include "sigparam/mesh/gltf_io.h"
#include "sigparam/pipeline/bake.h"
#include "sigparam/signal/signal_extras.h"

namespace sigparam {
namespace {

nlohmann::json reportOf(BakeOutputs const& out) { return nlohmann::json::parse(*out.find("report.json")); }

bool warnsOfPairing(nlohmann::json const& r) {
  for (auto const& w : r["warnings"])
    if (w.get<std::string>().find("found no surface of the signal mesh") != std::string::npos) return true;
  return false;
}

BakeOptions small() {
  BakeOptions o;
  o.size = 64;
  o.threads = 0;
  o.preview = false;
  return o;
}

TEST(Pairing, AMismatchedPairWarnsAndAMatchedPairDoesNot) {
  for (std::string const model : {"mushroom", "lion-head", "nefertiti", "fandisk"}) {
    auto out = bake(testing::bundledPair(model), small(), {});
    ASSERT_TRUE(out.isOk()) << model << ": " << out.status().toString();
    nlohmann::json const r = reportOf(*out);
    EXPECT_FALSE(warnsOfPairing(r)) << model << ": " << r["warnings"].dump();
    EXPECT_LE(r["pairing"]["missed_share"].get<double>(), 0.01) << model;
    EXPECT_EQ(r["pairing"]["points"], 50000);
  }
  // mushroom-low with fandisk-high as its source: most shots find nothing within 5 %.
  BakeInputs in = testing::bundledPair("mushroom");
  BakeInputs const fandisk = testing::bundledPair("fandisk");
  in.signal_bytes = fandisk.signal_bytes;
  in.signal_name = fandisk.signal_name;
  auto out = bake(in, small(), {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  nlohmann::json const r = reportOf(*out);
  EXPECT_TRUE(warnsOfPairing(r)) << r["warnings"].dump();
  EXPECT_GT(r["pairing"]["missed_share"].get<double>(), 0.5);
  EXPECT_GT(r["pairing"]["distance"]["p50"].get<double>(), r["pairing"]["max_distance"].get<double>());
  // Without a signal mesh there is nothing to pair.
  BakeInputs own = testing::bundledPair("mushroom");
  own.signal_bytes.clear();
  auto self = bake(own, small(), {});
  ASSERT_TRUE(self.isOk());
  EXPECT_FALSE(reportOf(*self).contains("pairing"));
}

TEST(Pairing, TheBoundIsRecordedForEvalAndAMalformedOneIsRefused) {
  BakeOptions o = small();
  o.max_distance = "0.001";  // absolute, in the meshes' units: most of mushroom's shots miss it
  auto out = bake(testing::bundledPair("mushroom"), o, {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  nlohmann::json const r = reportOf(*out);
  EXPECT_DOUBLE_EQ(r["pairing"]["max_distance"].get<double>(), 0.001);
  EXPECT_EQ(r["pairing"]["max_distance_option"], "0.001");
  auto loaded = loadGltf(*out->find("result.glb"), "result.glb");
  ASSERT_TRUE(loaded.isOk());
  auto extras = readSignalExtras(loaded->asset_extras_json);
  ASSERT_TRUE(extras.isOk() && extras->has_value());
  EXPECT_DOUBLE_EQ((*extras)->max_distance, 0.001);
  o.max_distance = "10%";
  auto wide = bake(testing::bundledPair("mushroom"), o, {});
  ASSERT_TRUE(wide.isOk());
  EXPECT_NEAR(reportOf(*wide)["pairing"]["max_distance"].get<double>(),
              2 * reportOf(*bake(testing::bundledPair("mushroom"), small(), {}))["pairing"]["max_distance"].get<double>(),
              1e-12);
  for (char const* bad : {"", "-1", "5 %", "0%", "101%", "abc", "1e999", "%"}) {
    o.max_distance = bad;
    EXPECT_EQ(validateBakeOptions(o).code(), StatusCode::kInvalidArgument) << "'" << bad << "'";
  }
}

}  // namespace
}  // namespace sigparam
