// The whole bake (pipeline/bake.h): load → signal → charts → tensors → param → pack → [tune →] bake
// → eval.
#include "sigparam/pipeline/bake.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>

#include "sigparam/atlas/atlas.h"
#include "sigparam/bake/bake.h"
#include "sigparam/image/png_io.h"
#include "sigparam/charts/chart.h"
#include "sigparam/charts/segment.h"
#include "sigparam/eval/atlas_check.h"
#include "sigparam/eval/sae.h"
#include "sigparam/mesh/gltf_io.h"
#include "sigparam/mesh/mesh_io.h"
#include "sigparam/mesh/topology.h"
#include "sigparam/metric/energy.h"
#include "sigparam/metric/face_tensors.h"
#include "sigparam/param/parameterize_chart.h"
#include "sigparam/signal/normal_shooting.h"
#include "sigparam/signal/signal_extras.h"
#include "sigparam/signal/signal_spec.h"
#include "sigparam/signal/vertex_attribute_signal.h"

namespace sigparam {
namespace {

using Clock = std::chrono::steady_clock;


class StageTimer {
 public:
  explicit StageTimer(nlohmann::json& seconds) : seconds_(seconds), start_(Clock::now()), last_(start_) {}
  void lap(std::string const& stage) {
    auto now = Clock::now();
    double s = std::chrono::duration<double>(now - last_).count();
    seconds_[stage] = seconds_.value(stage, 0.0) + s;
    last_ = now;
  }
  void total() { seconds_["total"] = std::chrono::duration<double>(Clock::now() - start_).count(); }

 private:
  nlohmann::json& seconds_;
  Clock::time_point start_, last_;
};

}  // namespace

Status validateBakeOptions(BakeOptions const& o) {
  if (!parseMetric(o.metric)) {
    return invalidArgument("options.metric: '" + o.metric + "' is not linear, constant or stretch");
  }
  if (Result<SignalSpec> s = parseSignalSpec(o.signal_kind); !s) {
    return invalidArgument("options.signal_kind: " + s.status().message());
  }
  if (o.charts != "auto" && o.charts != "uv" && o.charts != "components" &&
      o.charts.rfind("attribute:", 0) != 0) {
    return invalidArgument("options.charts: '" + o.charts +
                           "' is not auto, uv, components or attribute:NAME");
  }
  if (o.charts.rfind("attribute:", 0) == 0 && o.charts.size() == std::string("attribute:").size()) {
    return invalidArgument("options.charts: attribute: needs a name, e.g. attribute:_CHART");
  }
  if (o.size < 0) return invalidArgument("options.size: must be positive (or 0 to choose)");
  if (o.max_size < 1) return invalidArgument("options.max_size: must be positive");
  if (o.size > o.max_size) {
    return resourceExhausted("options.size: " + std::to_string(o.size) + " exceeds the limit of " +
                             std::to_string(o.max_size) + " texels");
  }
  if (o.size > 0 && o.size < 8) return invalidArgument("options.size: at least 8 texels");
  if (!(o.target_sae >= 0) || !std::isfinite(o.target_sae)) {
    return invalidArgument("options.target_sae: must be a finite number >= 0");
  }
  if (o.target_sae > 0 && o.max_size < 64) {
    return invalidArgument("options.max_size: --target-sae searches sizes from 64 up; max_size is " +
                           std::to_string(o.max_size));
  }
  if (o.size > 0 && o.target_sae > 0) {
    return invalidArgument("options.size and options.target_sae: give one or the other");
  }
  if (o.bits != 8 && o.bits != 16) return invalidArgument("options.bits: must be 8 or 16");
  if (o.gutter < 0 || o.gutter > 64) return invalidArgument("options.gutter: must be in 0..64");
  if (!std::isfinite(o.stretch_fraction) || o.stretch_fraction > kMaxStretchFraction ||
      (o.stretch_fraction >= 0 && o.stretch_fraction < kMinStretchFraction)) {
    return invalidArgument(
        "options.stretch_fraction: must be < 0 (the metric's default) or in [0.001, 100]; below "
        "0.001 triangles where the signal is flat collapse (docs/RESULTS.md, Stretch fraction)");
  }
  if (o.tune_stretch_fraction && o.stretch_fraction >= 0) {
    return invalidArgument(
        "options.tune_stretch_fraction and options.stretch_fraction: give one or the other");
  }
  if (o.tune_stretch_fraction && o.metric == "stretch") {
    return invalidArgument(
        "options.tune_stretch_fraction: the stretch metric has no stretch fraction to tune");
  }
  if (o.threads < 0 || o.threads > 256) return invalidArgument("options.threads: must be in 0..256");
  if (o.max_faces < 1) return invalidArgument("options.max_faces: must be positive");
  return Status::ok();
}

namespace {

// Wraps the caller's callback so a stage reports its own fraction.
ProgressCallback stageProgress(ProgressCallback const& cb, std::string const& stage) {
  if (!cb) return {};
  return [cb, stage](Progress const& p) {
    Progress q = p;
    q.stage = stage;
    return cb(q);
  };
}

// The seed of the tuning's SAE points: splitmix64's output function of seed + 1, so the points are
// not those of the reported measurement (seeded with `seed`) nor a shifted copy of them.
uint64_t tuneSeed(uint64_t seed) {
  uint64_t z = seed + 1 + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

TextureBakeOptions textureOptions(BakeOptions const& o, int size) {
  TextureBakeOptions bo;
  bo.width = bo.height = size;
  bo.gutter = o.gutter;
  bo.threads = o.threads;
  bo.max_size = std::max(o.max_size, 1);
  return bo;
}

// The SAE of what is stored: `png` decoded again, measured on `mesh`.
Result<SaeResult> measureStored(std::string const& png, Mesh const& mesh, SignalEncoding const& encoding,
                                Signal const& signal, SaeOptions const& so) {
  Result<Image> stored = decodePng(png);
  if (!stored) return internalError("eval: the baked PNG does not decode: " + stored.status().message());
  return measureSae(mesh, *stored, encoding, signal, so);
}

Result<LoadedMesh> loadInput(std::string const& bytes, std::string const& name, std::string const& what,
                             BakeOptions const& o) {
  if (bytes.empty()) return invalidArgument(what + ": empty input");
  MeshLoadOptions lo;
  lo.allow_external_uris = false;
  lo.gltf.max_faces = static_cast<int>(std::min<int64_t>(o.max_faces, 2'000'000'000));
  std::string const label = name.empty() ? what : name;
  std::string const fmt = meshFormatFromName(label);
  // Bytes without a known extension are taken as glTF (GLB or JSON), which the loader detects.
  std::string const effective = fmt.empty() ? label + ".glb" : label;
  Result<LoadedMesh> m = loadMeshBytes(bytes, effective, lo);
  if (!m) return Status(m.status().code(), what + ": " + m.status().message());
  return m;
}

}  // namespace

Result<BakeOutputs> bake(BakeInputs const& in, BakeOptions const& o, ProgressCallback const& progress) {
  if (Status s = validateBakeOptions(o); !s) return s;
  nlohmann::json rj;
  nlohmann::json seconds = nlohmann::json::object();
  StageTimer timer(seconds);
  Metric const metric = *parseMetric(o.metric);
  SignalSpec const spec = *parseSignalSpec(o.signal_kind);
  int const threads = o.threads;

  // ---- load
  if (!report(progress, {"load", 0, 0, 0, ""})) return cancelled("cancelled");
  Result<LoadedMesh> target = loadInput(in.mesh_bytes, in.mesh_name, "mesh", o);
  if (!target) return target.status();
  Mesh& mesh = target->mesh;
  if (mesh.numFaces() > o.max_faces) {
    return resourceExhausted("mesh: " + std::to_string(mesh.numFaces()) +
                             " faces exceed the limit of " + std::to_string(o.max_faces));
  }
  nlohmann::json warnings = nlohmann::json::array();
  for (auto const& w : target->warnings) warnings.push_back("mesh: " + w);
  std::unique_ptr<LoadedMesh> high;
  if (!in.signal_bytes.empty()) {
    Result<LoadedMesh> h = loadInput(in.signal_bytes, in.signal_name, "signal", o);
    if (!h) return h.status();
    for (auto const& w : h->warnings) warnings.push_back("signal: " + w);
    high = std::make_unique<LoadedMesh>(std::move(h).value());
  }
  timer.lap("load");

  // ---- signal
  if (!report(progress, {"signal", 0, 0, 0, ""})) return cancelled("cancelled");
  std::unique_ptr<Signal> signal;
  if (high) {
    ShootingOptions so;
    so.threads = threads;
    Result<std::unique_ptr<Signal>> s = makeShotSignal(mesh, high->mesh, spec, so);
    if (!s) return Status(s.status().code(), "signal: " + s.status().message());
    signal = std::move(s).value();
  } else {
    Result<std::unique_ptr<Signal>> s = makeVertexAttributeSignal(mesh, spec);
    if (!s) return Status(s.status().code(), "signal: " + s.status().message());
    signal = std::move(s).value();
  }
  SignalEncoding const encoding = defaultEncoding(spec, signal->channels());
  timer.lap("signal");

  // ---- charts
  if (!report(progress, {"charts", 0, 0, 0, ""})) return cancelled("cancelled");
  ChartSet charts;
  if (o.charts == "auto") {
    charts = segmentCharts(mesh, signal.get(), SegmentOptions{}, stageProgress(progress, "charts"));
  } else if (o.charts == "components") {
    charts = makeDisks(mesh, chartsFromComponents(mesh));
  } else if (o.charts == "uv") {
    Result<ChartSet> c = chartsFromUvIslands(mesh);
    if (!c) return c.status();
    charts = makeDisks(mesh, *c);
  } else {
    Result<ChartSet> c = chartsFromAttribute(mesh, o.charts.substr(std::string("attribute:").size()));
    if (!c) return c.status();
    charts = makeDisks(mesh, *c);
  }
  timer.lap("charts");

  // ---- tensors
  TensorOptions to;
  to.threads = threads;
  // The paper fits each quadratic to the 15 nearest subvertices. Shot signals are piecewise linear
  // with kinks at the high-resolution mesh's edges (and jumps where rays switch sheets), and a
  // 15-point fit amplifies those into large spurious Hessians, which the linear metric then spends
  // texels on. 40 points (still within the face and its three neighbours) measured better on the
  // bundled models: docs/RESULTS.md, "Fit size".
  to.fit_points = kBakeFitPoints;
  Result<FaceTensors> tensors = computeFaceTensors(mesh, *signal, to, stageProgress(progress, "tensors"));
  if (!tensors) return tensors.status();
  timer.lap("tensors");

  // ---- param
  AtlasBuildOptions ao;
  ao.metric = metric;
  ao.stretch_fraction = o.stretch_fraction;
  Result<ParameterizedCharts> param =
      parameterizeCharts(mesh, charts, *tensors, ao, stageProgress(progress, "param"));
  if (!param) return param.status();
  timer.lap("param");

  // ---- size choice, pack, bake, eval
  std::vector<int> all_faces(mesh.numFaces());
  for (int f = 0; f < mesh.numFaces(); ++f) all_faces[f] = f;
  int size = o.size > 0 ? o.size : 512;
  bool const by_target = o.target_sae > 0;
  SaePrediction predicted;
  Result<AtlasResult> atlas = internalError("no atlas");
  if (by_target) {
    // Smallest power of two whose predicted SAE meets the target.
    bool met = false;
    for (size = 64; size <= o.max_size; size *= 2) {
      if (!report(progress, {"pack", 0, 0, 0, "trying " + std::to_string(size)})) {
        return cancelled("cancelled");
      }
      atlas = packAtlas(mesh, *param, size, size, o.gutter, stageProgress(progress, "pack"));
      if (!atlas) return atlas.status();
      predicted = predictedSae(*tensors, atlas->mesh, all_faces, size, size);
      if (predicted.rms <= o.target_sae) {
        met = true;
        break;
      }
      if (size > o.max_size / 2) break;
    }
    if (!met) warnings.push_back("target SAE is not predicted to be met within max_size " +
                                 std::to_string(o.max_size));
  } else {
    atlas = packAtlas(mesh, *param, size, size, o.gutter, stageProgress(progress, "pack"));
    if (!atlas) return atlas.status();
    predicted = predictedSae(*tensors, atlas->mesh, all_faces, size, size);
  }
  timer.lap("pack");

  // ---- tune: λ chosen by measured SAE at this size (BakeOptions::tune_stretch_fraction)
  nlohmann::json tune_tries = nlohmann::json::array();
  std::string png;  // with tuning: the winning try's texture, which the first bake below reuses
  if (o.tune_stretch_fraction) {
    SaeOptions so;
    so.samples = kTuneSamples;
    so.seed = tuneSeed(o.seed);  // not the reported measurement's points
    so.threads = threads;
    AtlasCheckOptions tco;
    tco.threads = threads;
    size_t const n = std::size(kTuneStretchFractions);
    double const default_lambda = param->stretch_fraction;
    double best_rms = std::numeric_limits<double>::infinity();
    double best_lambda = -1;
    std::optional<ParameterizedCharts> best_param;  // empty while the best is the default λ's
    std::optional<AtlasResult> best_atlas;
    std::string best_png;
    for (size_t i = 0; i < n; ++i) {
      double const lambda = kTuneStretchFractions[i];
      char label[64];
      std::snprintf(label, sizeof label, "stretch fraction %g", lambda);
      // Progress of try i: its param, pack and bake fill slices of [i/n, (i+1)/n).
      auto slice = [&progress, i, n, &label](double lo, double hi) -> ProgressCallback {
        if (!progress) return {};
        return [&progress, i, n, lo, hi, &label](Progress const& q) {
          double const f = lo + (hi - lo) * std::clamp(q.fraction, 0.0, 1.0);
          return progress({"tune", (double(i) + f) / double(n), q.iteration, q.energy,
                           std::string(label) + (q.message.empty() ? "" : ", " + q.message)});
        };
      };
      if (!report(progress, {"tune", double(i) / n, 0, 0, label})) return cancelled("cancelled");
      // One λ that cannot be baked is skipped (the others, and the default, may still be fine);
      // a cancellation ends the bake.
      auto skip = [&](Status const& s) {
        warnings.push_back(std::string("tune: ") + label + " skipped: " + s.toString());
        tune_tries.push_back({{"stretch_fraction", lambda}, {"sae", nullptr}, {"error", s.toString()}});
      };
      Result<ParameterizedCharts> computed = internalError("unused");
      ParameterizedCharts const* p = &*param;  // the default λ's parameterization exists already
      if (lambda != default_lambda) {
        ao.stretch_fraction = lambda;
        computed = parameterizeCharts(mesh, charts, *tensors, ao, slice(0.0, 0.5));
        if (!computed) {
          if (computed.status().code() == StatusCode::kCancelled) return computed.status();
          skip(computed.status());
          continue;
        }
        p = &*computed;
      }
      Result<AtlasResult> a = packAtlas(mesh, *p, size, size, o.gutter, slice(0.5, 0.7));
      if (!a) {
        if (a.status().code() == StatusCode::kCancelled) return a.status();
        skip(a.status());
        continue;
      }
      if (AtlasCheck const ck = checkAtlas(a->mesh, size, size, tco); !ck.valid()) {
        skip(internalError("atlas check failed: " + std::to_string(ck.flipped_triangles) +
                           " flipped triangles, " + std::to_string(ck.overlapping_texels) +
                           " overlapping texels"));
        continue;
      }
      Result<Image> image = bakeTexture(a->mesh, *signal, encoding, textureOptions(o, size), slice(0.7, 0.9));
      if (!image) {
        if (image.status().code() == StatusCode::kCancelled) return image.status();
        skip(image.status());
        continue;
      }
      Result<std::string> encoded = encodePng(*image, o.bits);  // measure what would be stored
      if (!encoded) return encoded.status();
      Result<SaeResult> m = measureStored(*encoded, a->mesh, encoding, *signal, so);
      if (!m) return m.status();
      tune_tries.push_back({{"stretch_fraction", lambda}, {"sae", m->rms}});
      if (m->rms < best_rms) {  // the first of equals wins: deterministic
        best_rms = m->rms;
        best_lambda = lambda;
        if (lambda == default_lambda) {
          best_param.reset();
        } else {
          best_param = std::move(*computed);
        }
        best_atlas = std::move(*a);
        best_png = std::move(*encoded);
      }
    }
    if (!best_atlas) {
      warnings.push_back("tune: no stretch fraction could be baked; kept the default");
    } else {
      if (best_lambda != default_lambda) param = std::move(*best_param);
      atlas = std::move(*best_atlas);
      predicted = predictedSae(*tensors, atlas->mesh, all_faces, size, size);
      png = std::move(best_png);
    }
    timer.lap("tune");
  }

  SaeResult sae;
  std::vector<int> baked_sizes;  // every size baked and measured, in order
  // A doubling that lowers the measured SAE by less than this factor stops the step up: the error
  // is then dominated by something more texels do not fix (8-bit quantization, a signal
  // discontinuity), and going on to max_size would only cost time and memory.
  double const kMinGainPerDoubling = 1.3;
  double previous_rms = 0;
  for (;;) {
    if (!report(progress, {"bake", 0, 0, 0, std::to_string(size) + "x" + std::to_string(size)})) {
      return cancelled("cancelled");
    }
    if (png.empty()) {
      Result<Image> image = bakeTexture(atlas->mesh, *signal, encoding, textureOptions(o, size),
                                        stageProgress(progress, "bake"));
      if (!image) return image.status();
      Result<std::string> encoded = encodePng(*image, o.bits);
      if (!encoded) return encoded.status();
      png = std::move(encoded).value();
    }
    timer.lap("bake");

    // Measure what is stored: the PNG decoded again.
    if (!report(progress, {"eval", 0, 0, 0, ""})) return cancelled("cancelled");
    SaeOptions eo;
    eo.seed = o.seed;
    eo.threads = threads;
    Result<SaeResult> m = measureStored(png, atlas->mesh, encoding, *signal, eo);
    if (!m) return m.status();
    sae = *m;
    timer.lap("eval");
    baked_sizes.push_back(size);
    if (!by_target || sae.rms <= o.target_sae || size > o.max_size / 2) break;
    if (baked_sizes.size() > 1 && sae.rms * kMinGainPerDoubling > previous_rms) {
      warnings.push_back("doubling the size to " + std::to_string(size) +
                         " lowered the measured SAE by less than 1.3x; stopped there");
      break;
    }
    previous_rms = sae.rms;
    // The measurement missed the target: one size up, again until it is met, max_size is reached
    // or a doubling stops paying (the prediction leaves out chart borders and edge kinks, so on
    // scanned models it can be several times below the measurement; docs/RESULTS.md).
    size *= 2;
    png.clear();  // a new atlas: bake again
    atlas = packAtlas(mesh, *param, size, size, o.gutter, stageProgress(progress, "pack"));
    if (!atlas) return atlas.status();
    predicted = predictedSae(*tensors, atlas->mesh, all_faces, size, size);
    timer.lap("pack");
  }
  if (by_target && sae.rms > o.target_sae) {
    warnings.push_back("measured SAE " + std::to_string(sae.rms) + " misses the target " +
                       std::to_string(o.target_sae));
  }

  AtlasCheckOptions co;
  co.threads = threads;
  AtlasCheck check = checkAtlas(atlas->mesh, size, size, co);
  if (!check.valid()) {
    return internalError("atlas check failed: " + std::to_string(check.flipped_triangles) +
                         " flipped triangles, " + std::to_string(check.overlapping_texels) +
                         " overlapping texels, " + std::to_string(check.out_of_range_uvs) +
                         " UVs out of range");
  }

  // ---- result glb
  GltfWriteOptions wo;
  wo.asset_extras_json = writeSignalExtras(spec, encoding, "texture.png");
  wo.material_texture = spec.kind == SignalKind::kColor;
  wo.texture_uri = "texture.png";
  // glTF input: the result keeps its node hierarchy (atlas->mesh has the input's faces, in order,
  // with face_primitive); otherwise, or when it cannot be written, one mesh in one node.
  std::string flat_reason;
  Result<std::string> glb = writeGlbWithScene(atlas->mesh, *target, wo, &flat_reason);
  if (!glb) return glb.status();
  if (!target->scene.empty() && !flat_reason.empty()) {
    warnings.push_back("result.glb: node hierarchy not kept (" + flat_reason + ")");
  }
  timer.lap("write");
  timer.total();

  // ---- report
  rj["charts"] = param->charts.size();
  rj["size"] = {size, size};
  rj["metric"] = metricName(metric);
  rj["signal"] = spec.kindString();
  rj["bits"] = o.bits;
  rj["gutter"] = o.gutter;
  rj["faces"] = mesh.numFaces();
  rj["vertices"] = atlas->mesh.numVertices();
  nlohmann::json energies;
  for (Metric m : {Metric::kLinear, Metric::kConstant, Metric::kStretch}) {
    energies[metricName(m)] = chartEnergy(m, *tensors, atlas->mesh, all_faces).energy;
  }
  rj["energy"] = energies[metricName(metric)];
  rj["energies"] = energies;
  rj["sae"] = {{"predicted", predicted.rms},
               {"predicted_with_kinks", predicted.rms_with_kinks},
               {"measured", sae.rms},
               {"max", sae.max},
               {"samples", sae.samples}};
  if (by_target) {
    rj["sae"]["target"] = o.target_sae;
    rj["sae"]["baked_sizes"] = baked_sizes;
  }
  rj["utilization"] = check.utilization;
  rj["coverage"] = check.coverage;
  rj["stretch"] = check.stretch;
  rj["flipped_triangles"] = check.flipped_triangles;
  rj["overlapping_texels"] = check.overlapping_texels;
  rj["stretch_fraction"] = param->stretch_fraction;
  if (o.tune_stretch_fraction) {
    rj["stretch_fraction_tuning"] = {{"samples", kTuneSamples}, {"tries", tune_tries}};
  }
  nlohmann::json per_chart = nlohmann::json::array();
  for (size_t c = 0; c < param->charts.size(); ++c) {
    auto const& pc = param->charts[c];
    per_chart.push_back({{"faces", pc.faces.size()},
                         {"energy", pc.energy},
                         {"weight", pc.weight},
                         {"iterations", pc.iterations},
                         {"rotation", atlas->rotation[c] * 90}});
  }
  rj["chart_details"] = per_chart;
  rj["warnings"] = warnings;
  rj["seconds"] = seconds;
  BakeOutputs out;
  out.add("result.glb", std::move(glb).value());
  out.add("texture.png", std::move(png));
  out.add("report.json", rj.dump(2) + "\n");
  return out;
}

}  // namespace sigparam
