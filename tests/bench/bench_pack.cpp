// Benchmark of the pack stage (atlas/atlas.h packAtlas) on fandisk-low's parameterized charts (the
// bake's automatic charts, the linear metric, the normal of fandisk-high): the charts are made once,
// then each iteration packs them at the given size. Counters: charts and utilization.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>

#include "sigparam/atlas/atlas.h"
#include "sigparam/charts/segment.h"
#include "sigparam/mesh/gltf_io.h"
#include "sigparam/metric/face_tensors.h"
#include "sigparam/pipeline/bake.h"
#include "sigparam/signal/normal_shooting.h"

namespace {

using namespace sigparam;

std::optional<Mesh> load(char const* name) {
  std::ifstream in(std::string(SIGPARAM_TEST_DATA_DIR) + "/" + name, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  auto r = loadGltf(ss.str(), name);
  if (!r.isOk()) {
    std::fprintf(stderr, "bench_pack: %s: %s\n", name, r.status().toString().c_str());
    return std::nullopt;
  }
  return std::move(r->mesh);
}

struct FandiskCharts {
  Mesh mesh;
  std::optional<ParameterizedCharts> charts;
  FandiskCharts() {
    auto low = load("fandisk-low.glb"), high = load("fandisk-high.glb");
    if (!low || !high) return;
    mesh = std::move(*low);
    ShootingOptions so;
    so.threads = 0;
    auto signal = makeShotSignal(mesh, *high, *parseSignalSpec("normal"), so);
    if (!signal.isOk()) return;
    auto cs = segmentCharts(mesh, signal->get());
    if (!cs.isOk()) return;
    TensorOptions to;
    to.threads = 0;
    to.fit_points = kBakeFitPoints;
    auto tensors = computeFaceTensors(mesh, **signal, to);
    if (!tensors.isOk()) return;
    auto p = parameterizeCharts(mesh, *cs, *tensors, AtlasBuildOptions{});
    if (p.isOk()) charts = std::move(*p);
  }
};

FandiskCharts const& fandisk() {
  static FandiskCharts const f;
  return f;
}

void BM_PackFandisk(benchmark::State& state) {
  FandiskCharts const& f = fandisk();
  if (!f.charts) {
    state.SkipWithError("fandisk charts could not be made");
    return;
  }
  int const size = static_cast<int>(state.range(0));
  double utilization = 0;
  for (auto _ : state) {
    auto a = packAtlas(f.mesh, *f.charts, size, size, 2, {}, static_cast<int>(state.range(1)));
    if (!a.isOk()) {
      state.SkipWithError(a.status().toString().c_str());
      return;
    }
    utilization = a->utilization;
  }
  state.counters["charts"] = static_cast<double>(f.charts->charts.size());
  state.counters["utilization"] = utilization;
}
BENCHMARK(BM_PackFandisk)
    ->Args({1024, 1})->Args({1024, 2})->Args({2048, 1})->Args({2048, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
