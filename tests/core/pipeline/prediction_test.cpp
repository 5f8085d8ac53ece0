// report.json's prediction (metric/energy.h modelledSae): it is the fitted sum of the reported
// terms, and on bundled models it stays within the ±30 % band the fit was measured to
// (docs/RESULTS.md, "A prediction to trust"), where the Taylor prediction alone is 4-19x low.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>

#include "pipeline_inputs.h"
#include "sigparam/metric/energy.h"
#include "sigparam/pipeline/bake.h"

namespace sigparam {
namespace {

nlohmann::json reportOf(std::string const& model, BakeOptions const& o) {
  Result<BakeOutputs> out = bake(testing::bundledPair(model), o, {});
  EXPECT_TRUE(out.isOk()) << out.status().toString();
  if (!out) return {};
  return nlohmann::json::parse(*out->find("report.json"));
}

TEST(Prediction, IsTheFittedSumOfTheReportedTerms) {
  for (std::string const texels : {"point", "lsq"}) {
    for (int bits : {8, 16}) {
      BakeOptions o;
      o.size = 128;
      o.bits = bits;
      o.texels = texels;
      o.threads = 0;
      nlohmann::json const r = reportOf("mushroom", o);
      ASSERT_TRUE(r.contains("sae")) << texels << " " << bits;
      nlohmann::json const& t = r["sae"]["terms"];
      SaeModel const c = saeModel(texels == "lsq");
      double const area = t["area"].get<double>();
      double const e = c.taylor * t["taylor"].get<double>() + c.kink * t["kink"].get<double>() +
                       c.hot * t["hot"].get<double>() + c.border * t["border"].get<double>() +
                       c.quantization * t["quantization"].get<double>();
      double const predicted = r["sae"]["predicted"].get<double>();
      EXPECT_NEAR(predicted, std::sqrt(e / area), 1e-9 * predicted) << texels << " " << bits;
      // The rounding term: 3 channels of [-1, 1] in `bits` bits, Σ step²/12 per unit area.
      double const step = 2.0 / (std::ldexp(1.0, bits) - 1);
      EXPECT_NEAR(t["quantization"].get<double>(), 3 * step * step / 12 * area, 1e-12 * area);
      EXPECT_GT(t["kink"].get<double>(), 0);
      EXPECT_GT(t["border"].get<double>(), 0);
      EXPECT_GE(predicted, r["sae"]["predicted_taylor"].get<double>());
    }
  }
}

// A regression guard (these models are in the fit: docs/RESULTS.md measures each out of sample):
// two models at 512², defaults (tangent space, 8 bits) and object space at 16 bits, the measurement
// within 30 % of the prediction, where the Taylor prediction alone is 5.8-73x below it. (At 256²,
// mushroom's tangent-space bake measures 1.36x its prediction since bilinear gutters: a few hot
// spots at interior edges carry most of its error; docs/RESULTS.md "Bilinear gutters".)
TEST(Prediction, IsWithinItsBandOnBundledModels) {
  for (std::string const model : {"mushroom", "nefertiti"}) {
    for (bool object16 : {false, true}) {
      BakeOptions o;
      o.size = 512;
      o.threads = 0;
      if (object16) {
        o.bits = 16;
        o.normal_space = "object";
      }
      nlohmann::json const r = reportOf(model, o);
      ASSERT_TRUE(r.contains("sae")) << model;
      double const ratio = r["sae"]["measured"].get<double>() / r["sae"]["predicted"].get<double>();
      EXPECT_GT(ratio, 0.7) << model << (object16 ? " object, 16 bits" : " defaults");
      EXPECT_LT(ratio, 1.3) << model << (object16 ? " object, 16 bits" : " defaults");
      EXPECT_GT(r["sae"]["measured"].get<double>() / r["sae"]["predicted_taylor"].get<double>(), 3.0) << model;
      std::printf("%s 512 %s: measured / predicted %.3f\n", model.c_str(), object16 ? "object 16-bit" : "defaults",
                  ratio);
    }
  }
}

}  // namespace
}  // namespace sigparam
