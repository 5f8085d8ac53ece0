// Benchmark of the bake's load stage for one input (mesh/mesh_io.h loadMeshBytes): the GLB bytes
// already in memory (as the CLI and the server hand them over), parsed, validated and repaired.
#include <benchmark/benchmark.h>

#include <fstream>
#include <sstream>
#include <string>

#include "../core/signal/test_glb.h"
#include "sigparam/mesh/mesh_io.h"
#include "sigparam/mesh/topology.h"

namespace {

std::string readBytes(std::string const& name) {
  std::ifstream in(sigparam::test::testDataPath(name), std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Arg 0: fandisk-low (12,946 faces), 1: fandisk-high (207,136 faces).
void BM_LoadGlb(benchmark::State& state) {
  std::string const name = state.range(0) == 0 ? "fandisk-low.glb" : "fandisk-high.glb";
  std::string const bytes = readBytes(name);
  if (bytes.empty()) return state.SkipWithError(("cannot read " + name).c_str());
  int faces = 0;
  for (auto _ : state) {
    auto m = sigparam::loadMeshBytes(bytes, name);
    if (!m) return state.SkipWithError(m.status().toString().c_str());
    faces = m->mesh.numFaces();
    benchmark::DoNotOptimize(m->mesh.V.data());
  }
  state.counters["faces"] = faces;
}
BENCHMARK(BM_LoadGlb)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// fandisk-high's weld by position and face adjacency (mesh/topology.h), which the repair and most
// stages compute for their mesh.
void BM_WeldAndAdjacency(benchmark::State& state) {
  auto m = sigparam::loadMeshBytes(readBytes("fandisk-high.glb"), "fandisk-high.glb");
  if (!m) return state.SkipWithError(m.status().toString().c_str());
  for (auto _ : state) {
    std::vector<int> const weld = sigparam::weldByPosition(m->mesh);
    sigparam::FaceAdjacency const adj = sigparam::faceAdjacency(m->mesh, weld);
    benchmark::DoNotOptimize(adj.neighbour.data());
  }
  state.counters["faces"] = m->mesh.numFaces();
}
BENCHMARK(BM_WeldAndAdjacency)->Unit(benchmark::kMillisecond);

}  // namespace

// No BENCHMARK_MAIN() here: sigparam_bench links all tests/bench/*.cpp; bench_param.cpp defines it.
