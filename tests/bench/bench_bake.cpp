// Benchmarks of texture baking (bake/bake.h), SAE measurement (eval/sae.h) and atlas checks
// (eval/atlas_check.h) on lion-head-low (2,962 faces) with planar-projection UVs and an analytic
// 3-channel signal. Goal: bake + SAE at 512 well under 1 s on one thread.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "sigparam/bake/bake.h"
#include "sigparam/eval/atlas_check.h"
#include "sigparam/eval/sae.h"
#include "sigparam/mesh/gltf_io.h"

namespace {

using sigparam::Mesh;

// A smooth 3-channel function of the surface point (extrapolated barycentrics allowed).
class WavySignal : public sigparam::Signal {
 public:
  explicit WavySignal(Mesh const& m) : m_(m) {}
  int channels() const override { return 3; }
  void evaluate(sigparam::SurfacePoint const& p, double* out) const override {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) x += p.bary[k] * m_.V.row(m_.F(p.face, k)).transpose();
    out[0] = std::sin(3 * x.x()) * std::cos(2 * x.y());
    out[1] = std::cos(3 * x.z() + x.x());
    out[2] = std::sin(2 * x.y() - x.z());
  }
  sigparam::SignalEncoding encoding() const override { return {"normal", {-1, -1, -1}, {1, 1, 1}}; }

 private:
  Mesh const& m_;
};

struct Lion {
  Mesh mesh;
  bool ok = false;
  Lion() {
    std::ifstream in(std::string(SIGPARAM_TEST_DATA_DIR) + "/lion-head-low.glb", std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    auto r = sigparam::loadGltf(ss.str(), "lion-head-low.glb");
    if (!r.isOk()) {
      std::fprintf(stderr, "bench_bake: %s\n", r.status().toString().c_str());
      return;
    }
    mesh = std::move(r->mesh);
    // Planar projection of (x, y) into [0.02, 0.98]^2 (overlapping front/back: fine for speed).
    Eigen::Vector3d lo = mesh.V.colwise().minCoeff(), hi = mesh.V.colwise().maxCoeff();
    mesh.UV.resize(mesh.numVertices(), 2);
    for (int v = 0; v < mesh.numVertices(); ++v) {
      mesh.UV(v, 0) = 0.02 + 0.96 * (mesh.V(v, 0) - lo.x()) / (hi.x() - lo.x());
      mesh.UV(v, 1) = 0.02 + 0.96 * (mesh.V(v, 1) - lo.y()) / (hi.y() - lo.y());
    }
    ok = true;
  }
};
Lion const& lion() {
  static Lion const l;
  return l;
}

void BM_BakeTexture(benchmark::State& state) {
  Lion const& l = lion();
  if (!l.ok) return state.SkipWithError("cannot load lion-head-low.glb");
  WavySignal sig(l.mesh);
  sigparam::TextureBakeOptions opt;
  opt.width = opt.height = int(state.range(0));
  opt.threads = int(state.range(1));
  for (auto _ : state) {
    auto img = sigparam::bakeTexture(l.mesh, sig, sig.encoding(), opt);
    benchmark::DoNotOptimize(img);
  }
  state.counters["faces"] = l.mesh.numFaces();
}
BENCHMARK(BM_BakeTexture)
    ->Args({512, 1})
    ->Args({1024, 1})
    ->Args({1024, 2})
    ->Unit(benchmark::kMillisecond);

void BM_MeasureSae(benchmark::State& state) {
  Lion const& l = lion();
  if (!l.ok) return state.SkipWithError("cannot load lion-head-low.glb");
  WavySignal sig(l.mesh);
  sigparam::TextureBakeOptions opt;
  opt.width = opt.height = int(state.range(0));
  sigparam::Image img = *sigparam::bakeTexture(l.mesh, sig, sig.encoding(), opt);
  sigparam::quantizeImage(img, 8);
  sigparam::SaeOptions so;  // 200,000 samples
  double rms = 0;
  for (auto _ : state) {
    auto r = sigparam::measureSae(l.mesh, img, sig.encoding(), sig, so);
    rms = r->rms;
  }
  state.counters["rms"] = rms;
}
BENCHMARK(BM_MeasureSae)->Arg(512)->Unit(benchmark::kMillisecond);

void BM_BakeAndSae512(benchmark::State& state) {
  Lion const& l = lion();
  if (!l.ok) return state.SkipWithError("cannot load lion-head-low.glb");
  WavySignal sig(l.mesh);
  sigparam::TextureBakeOptions opt;  // 512 x 512
  for (auto _ : state) {
    sigparam::Image img = *sigparam::bakeTexture(l.mesh, sig, sig.encoding(), opt);
    sigparam::quantizeImage(img, 8);
    auto r = sigparam::measureSae(l.mesh, img, sig.encoding(), sig);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_BakeAndSae512)->Unit(benchmark::kMillisecond);

void BM_CheckAtlas(benchmark::State& state) {
  Lion const& l = lion();
  if (!l.ok) return state.SkipWithError("cannot load lion-head-low.glb");
  int const size = int(state.range(0));
  for (auto _ : state) {
    auto c = sigparam::checkAtlas(l.mesh, size, size, {int(state.range(1))});
    benchmark::DoNotOptimize(c);
  }
}
BENCHMARK(BM_CheckAtlas)
    ->Args({1024, 1})
    ->Args({4096, 1})
    ->Args({4096, 2})
    ->Unit(benchmark::kMillisecond);

}  // namespace
