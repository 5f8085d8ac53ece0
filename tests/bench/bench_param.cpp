// Benchmark of one-chart parameterization on lion-head-low (its small hole filled by a fan so that
// it is a disk) and on nefertiti-high, with analytic-signal tensors.
#include <benchmark/benchmark.h>

#include "../core/param/param_test_support.h"
#include "sigparam/param/parameterize_chart.h"
#include "sigparam/util/allocator.h"

namespace {

using namespace sigparam;

void runParam(benchmark::State& state, char const* model, ParamOptions const& o) {
  ChartProblem const p = param_test::loadChartProblem(model);
  ChartParamResult last;
  for (auto _ : state) {
    auto r = parameterizeChart(p, o);
    if (!r) {
      state.SkipWithError(r.status().toString().c_str());
      return;
    }
    last = std::move(*r);
    benchmark::DoNotOptimize(last.uv.data());
  }
  state.counters["faces"] = static_cast<double>(p.F.rows());
  state.counters["iterations"] = last.iterations;
  state.counters["objective"] = last.objective;
  state.counters["energy/initial"] = last.energy / last.initial_energy;
  state.counters["energy/stretch_opt"] = last.energy / last.stretch_optimum_energy;
}

ParamOptions options(ParamMetric metric, bool multilevel = true, int hierarchy_min_faces = 4000) {
  ParamOptions o;
  o.metric = metric;
  o.multilevel = multilevel;
  o.hierarchy_min_faces = hierarchy_min_faces;
  return o;
}

void BM_ParamLionHeadLinear(benchmark::State& s) {
  runParam(s, "lion-head-low.glb", options(ParamMetric::kLinear));
}
void BM_ParamLionHeadLinearSingleLevel(benchmark::State& s) {
  runParam(s, "lion-head-low.glb", options(ParamMetric::kLinear, false));
}
void BM_ParamLionHeadConstant(benchmark::State& s) {
  runParam(s, "lion-head-low.glb", options(ParamMetric::kConstant));
}
void BM_ParamLionHeadStretch(benchmark::State& s) {
  runParam(s, "lion-head-low.glb", options(ParamMetric::kStretch));
}
// nefertiti-high (8,992 faces, one disk) as a single chart, without and with the multiresolution
// hierarchy (ParamOptions::hierarchy_min_faces).
void BM_ParamNefertitiHighFlat(benchmark::State& s) {
  runParam(s, "nefertiti-high.glb", options(ParamMetric::kLinear, true, 0));
}
void BM_ParamNefertitiHighHierarchy(benchmark::State& s) {
  runParam(s, "nefertiti-high.glb", options(ParamMetric::kLinear));
}
BENCHMARK(BM_ParamNefertitiHighFlat)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParamNefertitiHighHierarchy)->Unit(benchmark::kMillisecond);

BENCHMARK(BM_ParamLionHeadLinear)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParamLionHeadLinearSingleLevel)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParamLionHeadConstant)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParamLionHeadStretch)->Unit(benchmark::kMillisecond);

}  // namespace
// The memory settings of the CLI and the server (util/allocator.h), so that the stages are measured
// as they run there; GLIBC_TUNABLES=glibc.malloc.hugetlb=0 measures them on 4 KiB pages.
int main(int argc, char** argv) {
  sigparam::configureProcessMemory(argv);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
