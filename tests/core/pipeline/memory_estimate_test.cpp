// The memory estimate of a bake (pipeline/memory_estimate.h) and the refusals it drives.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>

#include "pipeline_inputs.h"
#include "sigparam/pipeline/bake.h"
#include "sigparam/pipeline/memory_estimate.h"

namespace sigparam {
namespace {

BakeInputs mushroom() { return testing::bundledPair("mushroom"); }

TEST(MemoryEstimate, SumsItsMeasuredParts) {
  EXPECT_EQ(estimateBakeBytes(0, 0, 0, false), kBakeBaseBytes);
  EXPECT_EQ(estimateBakeBytes(1000, 4000, 512, false),
            kBakeBaseBytes + 1000 * kBakeBytesPerFace + 4000 * kBakeBytesPerSourceFace + 512 * 512 * kBakeBytesPerTexel);
  EXPECT_EQ(estimateBakeBytes(0, 0, 512, true) - estimateBakeBytes(0, 0, 512, false), 512 * 512 * kBakeTuneBytesPerTexel);
  // Least-squares texels: their system per texel and the quadrature's blocks in flight.
  EXPECT_EQ(estimateBakeBytes(0, 0, 512, false, true) - estimateBakeBytes(0, 0, 512, false),
            kBakeLsqBaseBytes + 512 * 512 * kBakeLsqBytesPerTexel);
  // ... and the tensors' samples they keep, per face and map up to their cap.
  EXPECT_EQ(estimateBakeBytes(1000, 0, 512, false, true, 2) - estimateBakeBytes(0, 0, 512, false, true, 2) -
                (estimateBakeBytes(1000, 0, 512, false, false, 2) - estimateBakeBytes(0, 0, 512, false, false, 2)),
            2 * latticeSampleBytes(1000, 4));
  EXPECT_EQ(estimateBakeBytes(1'000'000, 0, 512, false, true) - estimateBakeBytes(1'000'000, 0, 512, false),
            kBakeLsqBaseBytes + kBakeMaxLatticeSampleBytes + 512 * 512 * kBakeLsqBytesPerTexel);
  // One atlas per material: the final measurement holds every atlas's texture decoded.
  EXPECT_EQ(estimateBakeBytes(0, 0, 512, false, false, 1, 3) - estimateBakeBytes(0, 0, 512, false),
            2 * 512 * 512 * kBakeBytesPerTexelPerAtlas);
  // No overflow at the largest inputs the server admits: 2M faces, a 4M-face source, 8192².
  int64_t const big = estimateBakeBytes(2'000'000, 4'000'000, 8192, true);
  EXPECT_GT(big, int64_t(7) << 30);
  EXPECT_LT(big, int64_t(12) << 30);
}

// The tensors keep their samples for the least-squares texels only where the lattice quadrature
// can read them: a fixed size with least-squares texels, a shot signal, within the cap.
TEST(MemoryEstimate, TheTensorsKeepTheirSamplesOnlyForAFixedLeastSquaresBakeOfAShotSignal) {
  BakeOptions o;
  o.size = 128;  // texels "auto": least squares
  EXPECT_TRUE(keepsLatticeSamples(o, 10000, 3, true));
  EXPECT_FALSE(keepsLatticeSamples(o, 10000, 3, false)) << "a vertex attribute may jump at a shared position";
  int64_t const most = kBakeMaxLatticeSampleBytes / latticeSampleBytes(1, 3);
  EXPECT_TRUE(keepsLatticeSamples(o, most, 3, true));
  EXPECT_FALSE(keepsLatticeSamples(o, most + 1, 3, true));
  EXPECT_FALSE(keepsLatticeSamples(o, most, 4, true));
  o.size = 1024;  // point texels
  EXPECT_FALSE(keepsLatticeSamples(o, 10000, 3, true));
  o.texels = "lsq";
  EXPECT_TRUE(keepsLatticeSamples(o, 10000, 3, true));
  o.size = 0;
  o.target_sae = 0.01;  // a search: sizes of either kind
  EXPECT_FALSE(keepsLatticeSamples(o, 10000, 3, true));
}

TEST(MemoryEstimate, CheckNamesTheEstimateAndTheLimit) {
  BakeOptions o;
  EXPECT_TRUE(checkBakeMemory(1'000'000, 4'000'000, 8192, o).isOk()) << "0 = no limit";
  o.max_memory_bytes = 100LL << 20;
  EXPECT_TRUE(checkBakeMemory(1000, 1000, 512, o).isOk());
  Status s = checkBakeMemory(1000, 1000, 2048, o);
  EXPECT_EQ(s.code(), StatusCode::kResourceExhausted);
  EXPECT_NE(s.message().find("2048x2048"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("100 MiB"), std::string::npos) << s.message();
}

TEST(MemoryEstimate, ABakeOverItsLimitIsRefusedBeforeAnyHeavyStage) {
  BakeOptions o;
  o.size = 4096;  // about 0.7 GiB of texels
  o.max_memory_bytes = 256LL << 20;
  std::vector<std::string> stages;
  auto out = bake(mushroom(), o, [&](Progress const& p) {
    if (stages.empty() || stages.back() != p.stage) stages.push_back(p.stage);
    return true;
  });
  ASSERT_FALSE(out.isOk());
  EXPECT_EQ(out.status().code(), StatusCode::kResourceExhausted) << out.status().toString();
  EXPECT_NE(out.status().message().find("934 faces, 4608 source faces"), std::string::npos) << out.status().message();
  EXPECT_EQ(stages, std::vector<std::string>{"load"});
}

TEST(MemoryEstimate, TheTargetSaeSearchStopsAtTheLimitWithAWarning) {
  BakeOptions o;
  o.target_sae = 1e-9;  // unreachable: the search climbs until something stops it
  o.texels = "point";   // one estimate at every size (auto solves least squares up to 256²)
  o.max_memory_bytes = estimateBakeBytes(934, 4608, 256, false) + 1;
  auto out = bake(mushroom(), o, {});
  ASSERT_TRUE(out.isOk()) << out.status().toString();
  nlohmann::json const r = nlohmann::json::parse(*out->find("report.json"));
  EXPECT_LE(r["size"][0].get<int>(), 256);
  EXPECT_LE(r["memory_estimate_mb"].get<double>() * (1 << 20), static_cast<double>(o.max_memory_bytes) + (1 << 20));
  bool warned = false;
  for (auto const& w : r["warnings"]) warned |= w.get<std::string>().find("memory limit") != std::string::npos;
  EXPECT_TRUE(warned) << r["warnings"].dump();
}

}  // namespace
}  // namespace sigparam
