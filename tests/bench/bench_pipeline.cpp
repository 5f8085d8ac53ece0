// End-to-end benchmarks of the whole bake (pipeline/bake.h): load, shoot, charts, tensors, param,
// pack, bake, eval, write, on the bundled models. The per-stage seconds of the last run are reported
// as counters (the same numbers as report.json's "seconds").
#include <benchmark/benchmark.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sigparam/pipeline/bake.h"

namespace {

std::string slurp(std::string const& name) {
  std::ifstream f(std::string(SIGPARAM_TEST_DATA_DIR) + "/" + name, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void runBake(benchmark::State& state, std::string const& model, int size) {
  sigparam::BakeInputs in;
  in.mesh_bytes = slurp(model + "-low.glb");
  in.mesh_name = model + "-low.glb";
  in.signal_bytes = slurp(model + "-high.glb");
  in.signal_name = model + "-high.glb";
  sigparam::BakeOptions o;
  o.size = size;
  std::string report;
  for (auto _ : state) {
    auto out = sigparam::bake(in, o);
    if (!out.isOk()) {
      state.SkipWithError(out.status().toString().c_str());
      return;
    }
    report = *out->find("report.json");
  }
  nlohmann::json r = nlohmann::json::parse(report);
  for (auto const& [stage, seconds] : r["seconds"].items()) state.counters[stage] = seconds.get<double>();
  state.counters["charts"] = r["charts"].get<double>();
  state.counters["utilization"] = r["utilization"].get<double>();
}

void BM_BakeLionHead512(benchmark::State& state) { runBake(state, "lion-head", 512); }
void BM_BakeFandisk1024(benchmark::State& state) { runBake(state, "fandisk", 1024); }
void BM_BakeFandisk256(benchmark::State& state) { runBake(state, "fandisk", 256); }

BENCHMARK(BM_BakeLionHead512)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_BakeFandisk1024)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_BakeFandisk256)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace
