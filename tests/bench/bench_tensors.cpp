// Benchmark of the per-face tensor stage (metric/face_tensors.h) on fandisk-low (12,946 faces,
// 64 subfaces each): with a cheap analytic signal (the metric's own cost: sampling layout,
// stencils, least-squares operators, H~ and IMT) and with the normal of fandisk-high shot onto it
// (the full stage as the pipeline runs it). One thread.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

#include "sigparam/charts/segment.h"
#include "sigparam/mesh/gltf_io.h"
#include "sigparam/metric/face_tensors.h"
#include "sigparam/signal/normal_shooting.h"

namespace {

using sigparam::Mesh;

bool loadGlb(char const* name, Mesh* out) {
  std::ifstream in(std::string(SIGPARAM_TEST_DATA_DIR) + "/" + name, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  auto r = sigparam::loadGltf(ss.str(), name);
  if (!r.isOk()) {
    std::fprintf(stderr, "bench_tensors: %s: %s\n", name, r.status().toString().c_str());
    return false;
  }
  *out = std::move(r.value().mesh);
  return true;
}

struct Fandisk {
  Mesh low, high;
  bool ok = false;
  Fandisk() { ok = loadGlb("fandisk-low.glb", &low) && loadGlb("fandisk-high.glb", &high); }
};
Fandisk const& fandisk() {
  static Fandisk const f;
  return f;
}

// A smooth 3-channel function of the surface point (cost negligible next to the fits).
class AnalyticSignal : public sigparam::Signal {
 public:
  explicit AnalyticSignal(Mesh const& m) : m_(m) {}
  int channels() const override { return 3; }
  void evaluate(sigparam::SurfacePoint const& p, double* o) const override {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i) x += p.bary[i] * m_.V.row(m_.F(p.face, i)).transpose();
    o[0] = std::sin(3 * x.x()) * x.y();
    o[1] = x.z() * x.z() - x.x() * x.y();
    o[2] = std::cos(2 * x.y() + x.z());
  }
  sigparam::SignalEncoding encoding() const override { return {"attribute:_B", {0, 0, 0}, {1, 1, 1}}; }

 private:
  Mesh const& m_;
};

void BM_TensorSamplingAndStencils(benchmark::State& state) {
  Fandisk const& f = fandisk();
  if (!f.ok) return state.SkipWithError("fandisk not loaded");
  sigparam::TensorOptions o;
  o.fit_points = static_cast<int>(state.range(0));  // 15: the library's default; 40: the bake's
  o.fit_levels = static_cast<int>(state.range(1));  // 0: a fit per subface; 1: the bake's for a shot signal on 8k+ faces
  for (auto _ : state) {
    auto s = sigparam::TensorSampling::build(f.low, o);
    sigparam::TensorSampling::Stencil st;
    double acc = 0;
    for (int face = 0; face < f.low.numFaces(); ++face) {
      s->stencil(face, st);
      acc += st.weights.empty() ? 0 : st.weights[0][0];
    }
    benchmark::DoNotOptimize(acc);
    state.counters["samples"] = static_cast<double>(s->points().size());
  }
  state.counters["faces"] = f.low.numFaces();
}
BENCHMARK(BM_TensorSamplingAndStencils)->Args({15, 0})->Args({40, 0})->Args({40, 1})->Unit(benchmark::kMillisecond);

void BM_FaceTensorsAnalytic(benchmark::State& state) {
  Fandisk const& f = fandisk();
  if (!f.ok) return state.SkipWithError("fandisk not loaded");
  AnalyticSignal const sig(f.low);
  sigparam::TensorOptions o;
  o.fit_points = static_cast<int>(state.range(0));  // 15: the library's default; 40: the bake's
  for (auto _ : state) {
    auto t = sigparam::computeFaceTensors(f.low, sig, o);
    if (!t.isOk()) return state.SkipWithError(t.status().toString().c_str());
    benchmark::DoNotOptimize(t.value().htilde.data());
  }
  state.counters["faces"] = f.low.numFaces();
}
BENCHMARK(BM_FaceTensorsAnalytic)->Arg(15)->Arg(40)->Unit(benchmark::kMillisecond);

// The full stage with the shot normal signal (shooting setup, i.e. the BVH, outside the timing).
// Counters: seconds spent inside Signal::evaluateMany (shooting) versus the whole call.
class TimedSignal : public sigparam::Signal {
 public:
  explicit TimedSignal(sigparam::Signal const& s) : s_(s) {}
  int channels() const override { return s_.channels(); }
  void evaluate(sigparam::SurfacePoint const& p, double* o) const override { s_.evaluate(p, o); }
  void evaluateMany(std::vector<sigparam::SurfacePoint> const& pts, Eigen::MatrixXd& out) const override {
    auto const t0 = std::chrono::steady_clock::now();
    s_.evaluateMany(pts, out);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  sigparam::SignalEncoding encoding() const override { return s_.encoding(); }
  mutable double seconds = 0;

 private:
  sigparam::Signal const& s_;
};

// fandisk-high's normal shot onto fandisk-low; null (the benchmark skipped) when either fails.
std::unique_ptr<sigparam::Signal> shotFandiskNormal(benchmark::State& state) {
  Fandisk const& f = fandisk();
  if (!f.ok) {
    state.SkipWithError("fandisk not loaded");
    return nullptr;
  }
  auto shot = sigparam::makeShotSignal(f.low, f.high, sigparam::parseSignalSpec("normal").value());
  if (!shot.isOk()) {
    state.SkipWithError(shot.status().toString().c_str());
    return nullptr;
  }
  return std::move(shot).value();
}

void BM_FaceTensorsShotNormal(benchmark::State& state) {
  Fandisk const& f = fandisk();
  std::unique_ptr<sigparam::Signal> const shot = shotFandiskNormal(state);
  if (!shot) return;
  TimedSignal const sig(*shot);
  double total = 0;
  int iters = 0;
  for (auto _ : state) {
    auto const t0 = std::chrono::steady_clock::now();
    auto t = sigparam::computeFaceTensors(f.low, sig);
    total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++iters;
    if (!t.isOk()) return state.SkipWithError(t.status().toString().c_str());
    benchmark::DoNotOptimize(t.value().htilde.data());
  }
  state.counters["faces"] = f.low.numFaces();
  state.counters["shoot_s"] = sig.seconds / iters;
  state.counters["metric_s"] = (total - sig.seconds) / iters;
}
BENCHMARK(BM_FaceTensorsShotNormal)->Unit(benchmark::kMillisecond)->Iterations(2);

// The charts stage's segmentation (VSA with the signal term, one thread: its floods are serial) of
// fandisk-low with the normal shot from fandisk-high, as the bake runs it (default options).
void BM_SegmentFandiskShotNormal(benchmark::State& state) {
  Fandisk const& f = fandisk();
  std::unique_ptr<sigparam::Signal> const shot = shotFandiskNormal(state);
  if (!shot) return;
  int charts = 0;
  for (auto _ : state) {
    auto c = sigparam::segmentCharts(f.low, shot.get(), {});
    if (!c.isOk()) return state.SkipWithError(c.status().toString().c_str());
    charts = c.value().count;
    benchmark::DoNotOptimize(c.value().face_chart.data());
  }
  state.counters["faces"] = f.low.numFaces();
  state.counters["charts"] = charts;
}
BENCHMARK(BM_SegmentFandiskShotNormal)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

// No BENCHMARK_MAIN() here: sigparam_bench links all tests/bench/*.cpp; bench_param.cpp defines it.
