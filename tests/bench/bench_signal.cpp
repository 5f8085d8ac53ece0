// Benchmark of normal shooting (signal/normal_shooting.h): evaluateMany of ~400k points of
// fandisk-low against fandisk-high (207k triangles), one thread — the tensor stage's hot path.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "../core/signal/test_glb.h"
#include "sigparam/signal/normal_shooting.h"

namespace {

using sigparam::Mesh;

struct Fandisk {
  Mesh low, high;
  bool ok = false;
  Fandisk() {
    std::string err;
    ok = sigparam::test::loadTestGlb(sigparam::test::testDataPath("fandisk-low.glb"), &low, &err) &&
         sigparam::test::loadTestGlb(sigparam::test::testDataPath("fandisk-high.glb"), &high, &err);
    if (!ok) std::fprintf(stderr, "bench_signal: cannot load fandisk: %s\n", err.c_str());
  }
};
Fandisk const& fandisk() {
  static Fandisk const f;
  return f;
}

// count points, uniform barycentrics on uniformly random faces; sorted by face when by_face (the
// order in which the tensor stage asks for them).
std::vector<sigparam::SurfacePoint> points(Mesh const& m, int count, bool by_face) {
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> face(0, m.numFaces() - 1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<sigparam::SurfacePoint> pts(static_cast<size_t>(count));
  for (auto& p : pts) {
    p.face = face(rng);
    double a = u(rng), b = u(rng);
    if (a + b > 1) { a = 1 - a; b = 1 - b; }
    p.bary = Eigen::Vector3d(1 - a - b, a, b);
  }
  if (by_face) {
    std::stable_sort(pts.begin(), pts.end(), [](auto const& x, auto const& y) { return x.face < y.face; });
  }
  return pts;
}

void BM_ShotSignalBuild(benchmark::State& state) {
  Fandisk const& f = fandisk();
  if (!f.ok) return state.SkipWithError("fandisk not loaded");
  auto spec = *sigparam::parseSignalSpec("normal");
  sigparam::ShootingOptions opt;
  opt.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    auto s = sigparam::makeShotSignal(f.low, f.high, spec, opt);
    benchmark::DoNotOptimize(s);
  }
  state.counters["high_faces"] = static_cast<double>(f.high.numFaces());
}
BENCHMARK(BM_ShotSignalBuild)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ShotSignalEvaluateMany(benchmark::State& state) {
  Fandisk const& f = fandisk();
  if (!f.ok) return state.SkipWithError("fandisk not loaded");
  bool const by_face = state.range(0) != 0;
  sigparam::ShootingOptions opt;
  opt.threads = static_cast<int>(state.range(1));
  auto s = sigparam::makeShotSignal(f.low, f.high, *sigparam::parseSignalSpec("normal"), opt);
  if (!s.isOk()) return state.SkipWithError(s.status().toString().c_str());
  auto const pts = points(f.low, 400000, by_face);
  Eigen::MatrixXd out;
  for (auto _ : state) {
    (*s)->evaluateMany(pts, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(pts.size()));
  state.counters["points/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * static_cast<double>(pts.size()), benchmark::Counter::kIsRate);
  state.SetLabel(by_face ? "400k points sorted by face" : "400k points in random face order");
}
BENCHMARK(BM_ShotSignalEvaluateMany)->Args({0, 1})->Args({1, 1})->Args({1, 2})->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();

}  // namespace

// No BENCHMARK_MAIN() here: sigparam_bench is one executable of all tests/bench/*.cpp and exactly one
// file may define main (bench_param.cpp does today; linking benchmark::benchmark_main would be cleaner).
