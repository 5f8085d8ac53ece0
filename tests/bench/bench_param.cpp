// Benchmark of one-chart parameterization on lion-head-low (its small hole filled by a fan so that it
// is a disk), with analytic-signal tensors.
#include <benchmark/benchmark.h>

#include "../core/param/param_test_support.h"
#include "sigparam/param/parameterize_chart.h"
#include "sigparam/util/allocator.h"

namespace {

using namespace sigparam;

void runParam(benchmark::State& state, ParamMetric metric, bool multilevel) {
  ChartProblem const p = param_test::loadChartProblem("lion-head-low.glb");
  ParamOptions o;
  o.metric = metric;
  o.multilevel = multilevel;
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
  state.counters["energy/initial"] = last.energy / last.initial_energy;
  state.counters["energy/stretch_opt"] = last.energy / last.stretch_optimum_energy;
}

void BM_ParamLionHeadLinear(benchmark::State& s) { runParam(s, ParamMetric::kLinear, true); }
void BM_ParamLionHeadLinearSingleLevel(benchmark::State& s) { runParam(s, ParamMetric::kLinear, false); }
void BM_ParamLionHeadConstant(benchmark::State& s) { runParam(s, ParamMetric::kConstant, true); }
void BM_ParamLionHeadStretch(benchmark::State& s) { runParam(s, ParamMetric::kStretch, true); }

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
