// Progress and cancellation of a whole bake (docs/ARCHITECTURE.md "Pipeline"): the overall fraction
// never decreases and no stage is silent for more than 2 s, and a cancel in the middle of any stage
// ends the bake within 1 s. The input is the largest bundled pair: fandisk-low (12,946 faces) with the
// normals shot from fandisk-high (207,136 faces) at 2048² texels, on one thread (the slowest stages).
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "pipeline_inputs.h"
#include "sigparam/pipeline/bake.h"

namespace sigparam {
namespace {

using Clock = std::chrono::steady_clock;

BakeInputs fandisk() { return testing::bundledPair("fandisk"); }

BakeOptions large(int threads) {
  BakeOptions o;
  o.size = 2048;
  o.threads = threads;
  return o;
}

struct Event {
  double t;  // seconds since the bake started
  std::string stage;
  double fraction;  // within the stage
  double overall;
};

// One uncancelled bake's events on `threads` threads, recorded once per thread count.
std::vector<Event> const& recordedEvents(int threads = 1) {
  static std::map<int, std::vector<Event>> recorded;
  if (auto it = recorded.find(threads); it != recorded.end()) return it->second;
  std::vector<Event> ev;
  auto const t0 = Clock::now();
  auto out = bake(fandisk(), large(threads), [&](Progress const& p) {
    ev.push_back({std::chrono::duration<double>(Clock::now() - t0).count(), p.stage, p.fraction, p.overall});
    return true;
  });
  EXPECT_TRUE(out.isOk()) << out.status().toString();
  ev.push_back({std::chrono::duration<double>(Clock::now() - t0).count(), "(returned)", 1.0, 1.0});
  return recorded[threads] = std::move(ev);
}

void expectMonotoneAndNeverSilent(std::vector<Event> const& ev) {
  ASSERT_GE(ev.size(), 20u);
  EXPECT_LT(ev.front().t, 2.0) << "first event after " << ev.front().t << " s";
  std::vector<std::string> stages;
  for (size_t i = 1; i < ev.size(); ++i) {
    EXPECT_LE(ev[i].t - ev[i - 1].t, 2.0) << "silent from " << ev[i - 1].stage << " at " << ev[i - 1].t
                                          << " s to " << ev[i].stage << " at " << ev[i].t << " s";
    EXPECT_GE(ev[i].overall, ev[i - 1].overall) << ev[i].stage << " at " << ev[i].t << " s";
  }
  for (auto const& e : ev)
    if (stages.empty() || stages.back() != e.stage) stages.push_back(e.stage);
  // Every stage of a bake reports, each in one run of events, in pipeline order.
  std::vector<std::string> const want = {"load", "signal", "charts", "tensors", "param",
                                         "pack", "bake",   "eval",   "preview", "write",   "(returned)"};
  EXPECT_EQ(stages, want);
  // The last event before the return says the whole bake is done.
  EXPECT_DOUBLE_EQ(ev[ev.size() - 2].overall, 1.0);
  for (auto const& e : ev) {
    EXPECT_GE(e.overall, 0.0);
    EXPECT_LE(e.overall, 1.0);
  }
}

TEST(PipelineProgress, OverallNeverDecreasesAndNoStageIsSilentFor2s) {
  expectMonotoneAndNeverSilent(recordedEvents(1));
}

// On two threads the charts run beside the tensors (pipeline/bake.cpp): the events still come one
// stage after the other, and the tensors' work while the charts run keeps the charts' heartbeat.
TEST(PipelineProgress, ChartsBesideTheTensorsStillReportInOrder) {
  expectMonotoneAndNeverSilent(recordedEvents(2));
}

TEST(PipelineProgress, ACancelInTheMiddleOfEveryStageEndsTheBakeWithin1s) {
  auto const& ev = recordedEvents();
  // Per stage, the fraction of its middle event in the uncancelled run: the cancel comes at the
  // first event of the stage at or past it (ticks come every 50 ms, so their count varies).
  std::map<std::string, std::vector<double>> fractions;
  std::vector<std::string> order;
  for (auto const& e : ev) {
    if (e.stage == "(returned)") continue;
    if (!fractions.count(e.stage)) order.push_back(e.stage);
    fractions[e.stage].push_back(e.fraction);
  }
  ASSERT_GE(order.size(), 10u);
  for (std::string const& stage : order) {
    std::vector<double> const& f = fractions[stage];
    double const at = f[f.size() / 2];
    bool cancelled = false;
    double cancelled_fraction = 0;
    Clock::time_point cancelled_at;
    auto out = bake(fandisk(), large(0), [&](Progress const& p) {
      if (cancelled) return false;
      if (p.stage == stage && p.fraction >= at) {
        cancelled = true;
        cancelled_fraction = p.fraction;
        cancelled_at = Clock::now();
        return false;
      }
      return true;
    });
    double const latency = std::chrono::duration<double>(Clock::now() - cancelled_at).count();
    ASSERT_TRUE(cancelled) << stage << ": never reached the fraction " << at;
    EXPECT_EQ(out.status().code(), StatusCode::kCancelled) << stage << ": " << out.status().toString();
    EXPECT_LE(latency, 1.0) << "a cancel in " << stage << " at " << cancelled_fraction << " took " << latency << " s";
  }
}

}  // namespace
}  // namespace sigparam
