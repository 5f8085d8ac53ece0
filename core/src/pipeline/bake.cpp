// The whole bake (pipeline/bake.h): load → signal → charts → tensors → param → pack → [tune →] bake
// → eval.
#include "sigparam/pipeline/bake.h"
#include "sigparam/pipeline/bake_report.h"
#include "sigparam/pipeline/memory_estimate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>
#include <map>
#include <numeric>
#include <memory>
#include <mutex>
#include <optional>
#include <nlohmann/json.hpp>

#include "sigparam/atlas/atlas.h"
#include "sigparam/bake/bake.h"
#include "sigparam/bake/lsq_texels.h"
#include "sigparam/image/png_io.h"
#include "sigparam/charts/chart.h"
#include "sigparam/charts/segment.h"
#include "sigparam/eval/atlas_check.h"
#include "sigparam/eval/sae.h"
#include "sigparam/mesh/gltf_io.h"
#include "sigparam/mesh/mesh_io.h"
#include "sigparam/mesh/tangents.h"
#include "sigparam/mesh/topology.h"
#include "sigparam/metric/affine_rule.h"
#include "sigparam/metric/energy.h"
#include "sigparam/metric/face_tensors.h"
#include "sigparam/metric/lattice_signal.h"
#include "sigparam/param/parameterize_chart.h"
#include "sigparam/preview/preview.h"
#include "sigparam/signal/normal_shooting.h"
#include "sigparam/signal/signal_extras.h"
#include "sigparam/signal/signal_spec.h"
#include "sigparam/signal/tangent_space_signal.h"
#include "sigparam/signal/texture_signal.h"
#include "sigparam/signal/vertex_attribute_signal.h"
#include "sigparam/util/parallel.h"

namespace sigparam {
namespace {

using Clock = std::chrono::steady_clock;


// Seconds per stage: lap(stage) adds the time since the previous lap to that stage.
class StageTimer {
 public:
  explicit StageTimer(std::map<std::string, double>& seconds)
      : seconds_(seconds), start_(Clock::now()), last_(start_) {}
  void lap(std::string const& stage) {
    auto now = Clock::now();
    seconds_[stage] += std::chrono::duration<double>(now - last_).count();
    last_ = now;
  }
  void total() { seconds_["total"] = std::chrono::duration<double>(Clock::now() - start_).count(); }
  // Stages that ran at once: each one's own seconds; the next lap counts from now.
  void concurrent(std::map<std::string, double> const& own) {
    for (auto const& [stage, sec] : own) seconds_[stage] += sec;
    last_ = Clock::now();
  }

 private:
  std::map<std::string, double>& seconds_;
  Clock::time_point start_, last_;
};

}  // namespace

namespace {

// BakeOptions::max_distance as normal shooting takes it.
Result<ShootingOptions> shootingOptions(BakeOptions const& o) {
  ShootingOptions so;
  so.threads = o.threads;
  std::string text = o.max_distance;
  bool const percent = !text.empty() && text.back() == '%';
  if (percent) text.pop_back();
  char* end = nullptr;
  double const v = text.empty() ? NAN : std::strtod(text.c_str(), &end);
  if (!std::isfinite(v) || end != text.c_str() + text.size() || v < 0 || (percent && (v <= 0 || v > 100)))
    return invalidArgument("options.max_distance: '" + o.max_distance +
                           "' is not a distance >= 0 or a percentage in (0, 100] of the signal mesh's diagonal (\"5%\")");
  if (percent) {
    so.max_distance_fraction = v / 100;
  } else {
    so.max_distance = v;
  }
  return so;
}

Result<GltfWriteOptions::Material> materialSlot(BakeOptions const& o, SignalSpec const& spec, int channels);

// The maps of a bake: BakeOptions::maps split at commas (each trimmed, parsed as a signal kind),
// or the one map of signal_kind.
Result<std::vector<SignalSpec>> mapSpecs(BakeOptions const& o) {
  if (o.maps.empty()) {
    Result<SignalSpec> one = parseSignalSpec(o.signal_kind);
    if (!one) return invalidArgument("options.signal_kind: " + one.status().message());
    return std::vector<SignalSpec>{*one};
  }
  std::vector<SignalSpec> specs;
  size_t start = 0;
  for (;;) {
    size_t const comma = o.maps.find(',', start);
    std::string item = o.maps.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    item.erase(0, item.find_first_not_of(' '));
    item.erase(item.find_last_not_of(' ') + 1);
    Result<SignalSpec> spec = parseSignalSpec(item);
    if (!spec) return invalidArgument("options.maps: '" + item + "': " + spec.status().message());
    for (SignalSpec const& earlier : specs)
      if (earlier.kindString() == spec->kindString())
        return invalidArgument("options.maps: " + item + " is listed twice");
    specs.push_back(*spec);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (specs.size() < 2)
    return invalidArgument("options.maps: at least two maps, e.g. \"normal,basecolor\" (one map is options.signal_kind)");
  if (specs.size() > kMaxMaps)
    return invalidArgument("options.maps: at most " + std::to_string(kMaxMaps) + " maps in one atlas");
  return specs;
}

// A map's texture artifact: texture.png for a bake of one map, else texture-KIND.png.
std::string textureName(SignalSpec const& spec, bool several) {
  if (!several) return "texture.png";
  std::string kind = spec.kindString();
  std::replace(kind.begin(), kind.end(), ':', '-');
  return "texture-" + kind + ".png";
}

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
  if (o.texels != "point" && o.texels != "lsq" && o.texels != "auto")
    return invalidArgument("options.texels: '" + o.texels + "' is not auto, point or lsq");
  if (o.rounding != "aware" && o.rounding != "nearest")
    return invalidArgument("options.rounding: '" + o.rounding + "' is not aware or nearest");
  if (o.supersample < 0 || o.supersample > 4)
    return invalidArgument("options.supersample: must be 0 (automatic) or 1..4");
  if (o.uv != "optimize" && o.uv != "keep" && o.uv != "repack")
    return invalidArgument("options.uv: '" + o.uv + "' is not optimize, keep or repack");
  if (o.uv != "optimize" && o.charts != "auto")
    return invalidArgument("options.charts and options.uv: --uv " + o.uv +
                           " takes the target's TEXCOORD_0 islands as the charts; give no charts option");
  if (o.uv != "optimize" && o.stretch_fraction >= 0)
    return invalidArgument("options.stretch_fraction and options.uv: --uv " + o.uv +
                           " optimizes no parameterization, so a stretch fraction has nothing to weigh");
  if (o.uv != "optimize" && o.tune_stretch_fraction)
    return invalidArgument("options.tune_stretch_fraction and options.uv: --uv " + o.uv +
                           " optimizes no parameterization, so there is no stretch fraction to tune");
  if (o.atlas_per != "scene" && o.atlas_per != "material")
    return invalidArgument("options.atlas_per: '" + o.atlas_per + "' is not scene or material");
  if (o.gutter_rule != "auto" && o.gutter_rule != "footprint" && o.gutter_rule != "bilinear")
    return invalidArgument("options.gutter_rule: '" + o.gutter_rule + "' is not auto, footprint or bilinear");
  if (o.chart_count != "fixed" && o.chart_count != "budget")
    return invalidArgument("options.chart_count: '" + o.chart_count + "' is not fixed or budget");
  if (o.chart_count == "budget") {
    if (o.charts != "auto" || o.uv != "optimize")
      return invalidArgument("options.chart_count: budget chooses how many automatic charts; it needs charts auto "
                             "and uv optimize");
    if (o.target_sae > 0)
      return invalidArgument("options.chart_count: budget weighs the charts at one texture size; give options.size, "
                             "not options.target_sae");
  }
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
  if (o.normal_space != "tangent" && o.normal_space != "object") {
    return invalidArgument("options.normal_space: '" + o.normal_space + "' is not tangent or object");
  }
  if (Result<ShootingOptions> so = shootingOptions(o); !so) return so.status();
  static char const* const kSlots[] = {"auto", "none", "normal", "base-color", "emissive",
                                       "occlusion", "metallic-roughness", "orm"};
  if (std::find(std::begin(kSlots), std::end(kSlots), o.material_slot) == std::end(kSlots)) {
    return invalidArgument("options.material_slot: '" + o.material_slot +
                           "' is not auto, none, normal, base-color, emissive, occlusion, metallic-roughness or orm");
  }
  // What the signal kind alone decides (the channel count is checked once the signal is made).
  if (Result<GltfWriteOptions::Material> slot = materialSlot(o, *parseSignalSpec(o.signal_kind), -1); !slot)
    return slot.status();
  if (o.atlas_per == "material") {
    // Each material's slot names its own texture: a map without a slot could not be told apart.
    Result<std::vector<SignalSpec>> specs = mapSpecs(o);
    if (!specs) return specs.status();
    for (SignalSpec const& spec : *specs) {
      Result<GltfWriteOptions::Material> slot = materialSlot(o, spec, -1);
      if (!slot) return slot.status();
      if (*slot == GltfWriteOptions::Material::kNone)
        return invalidArgument("options.atlas_per: material needs every map in a material slot (each material's "
                               "slot names its own texture), and " + spec.kindString() +
                               " fills none here (an object-space normal map or an attribute): give "
                               "--material-slot, or --normal-space tangent");
    }
  }
  if (!o.maps.empty()) {
    Result<std::vector<SignalSpec>> specs = mapSpecs(o);
    if (!specs) return specs.status();
    if (o.signal_kind != "normal")
      return invalidArgument("options.maps and options.signal_kind: give one or the other (the maps name their kinds)");
    if (o.material_slot != "auto")
      return invalidArgument("options.material_slot: with options.maps every map fills its own automatic slot");
    if (o.target_sae > 0)
      return invalidArgument("options.target_sae: not with options.maps (which map's error?); give options.size");
    if (o.tune_stretch_fraction)
      return invalidArgument("options.tune_stretch_fraction: not with options.maps");
    std::vector<std::pair<GltfWriteOptions::Material, std::string>> slots;
    for (SignalSpec const& spec : *specs) {
      Result<GltfWriteOptions::Material> slot = materialSlot(o, spec, -1);
      if (!slot) return slot.status();
      if (*slot == GltfWriteOptions::Material::kNone) continue;
      for (auto const& [other, kind] : slots)
        if (other == *slot)
          return invalidArgument("options.maps: " + kind + " and " + spec.kindString() +
                                 " would fill the same material slot of result.glb");
      slots.emplace_back(*slot, spec.kindString());
    }
  }
  return Status::ok();
}

namespace {

// The caller's callback with Progress::overall filled in: each stage's share of the bake is its
// estimated cost (seconds of one core, from the measured rates of docs/BENCHMARKS.md; only the
// ratios matter), a stage counts with the largest fraction it reported and as done once a later
// stage reports, and the overall fraction never decreases. The estimates start from the input sizes
// (faces ≈ bytes / 24 for GLB) and are refined once the meshes are loaded.
class ProgressMeter {
 public:
  ProgressMeter(ProgressCallback user, BakeInputs const& in, BakeOptions const& o)
      : user_(std::move(user)), options_(o) {
    estimate(static_cast<double>(in.mesh_bytes.size()) / 24, static_cast<double>(in.signal_bytes.size()) / 24);
  }
  // Re-estimates the costs from the loaded face counts.
  void estimate(double faces, double source_faces, int atlases = 1) {
    double const n = options_.size > 0 ? options_.size : 512;
    double const texels = n * n * atlases;
    double const passes = options_.tune_stretch_fraction ? 1 + std::size(kTuneStretchFractions) : 1;
    bool const laid_out = options_.uv != "optimize";
    double const maps = options_.maps.empty() ? 1 : 1 + static_cast<double>(std::count(options_.maps.begin(), options_.maps.end(), ','));
    cost_ = {{"load", 1.0e-6 * (faces + source_faces)},
             {"signal", 1.0e-6 * source_faces},
             {"charts", (laid_out ? 1.0e-6 : 3.0e-5) * faces},  // --uv keep / repack: the islands only
             {"tensors", maps * 1.5e-4 * faces},
             {"param", (laid_out ? 1.0e-6 : 4.0e-5) * faces},
             {"pack", 3.0e-7 * texels},
             {"tune", options_.tune_stretch_fraction ? (passes - 1) * (4.0e-5 * faces + 1.2e-6 * texels + 0.3) : 0},
             // --chart-count budget: up to 6 more segmentations, parameterizations and packings
             {"budget", options_.chart_count == "budget" ? 6 * (7.0e-5 * faces + 3.0e-7 * texels) : 0},
             // least-squares texels: about 5x the point samples' (docs/RESULTS.md "Least-squares texels")
             {"bake", maps * (leastSquaresTexels(options_, static_cast<int>(n)) ? 3.0e-6 : 6.0e-7) * texels},
             {"eval", maps * (0.3 + 1.0e-7 * texels)},
             {"preview", options_.preview ? 0.1 + 2.0e-7 * (faces + source_faces) : 0},
             {"write", 1.0e-8 * texels + 1.0e-7 * faces}};
  }
  ProgressCallback callback() {
    if (!user_) return {};
    return [this](Progress const& p) { return forward(p); };
  }
  // One atlas of several (BakeOptions::atlas_per): the per-atlas stages' fractions from here on
  // fill [lo, hi) of each stage (its share of the faces).
  void part(double lo, double hi) {
    // The stage being left ends within the atlas it belonged to.
    if (!current_.empty()) done_[current_] = std::max(done_[current_], endOf(current_));
    current_.clear();
    part_lo_ = lo;
    part_hi_ = hi;
  }
  // The final event: every stage done.
  bool finish() {
    if (!user_) return true;
    for (auto& [stage, f] : done_) f = 1;
    Progress p;
    p.stage = "write";
    p.fraction = 1;
    p.message = "done";
    return forward(p);
  }

 private:
  bool forward(Progress const& p) {
    if (!current_.empty() && p.stage != current_) done_[current_] = std::max(done_[current_], endOf(current_));
    current_ = p.stage;
    double& f = done_[p.stage];
    double const lo = perAtlas(p.stage) ? part_lo_ : 0.0, hi = endOf(p.stage);
    f = std::max(f, lo + (hi - lo) * std::clamp(p.fraction, 0.0, 1.0));
    double sum = 0, total = 0;
    for (auto const& [stage, c] : cost_) {
      total += c;
      auto it = done_.find(stage);
      if (it != done_.end()) sum += c * it->second;
    }
    last_ = std::max(last_, total > 0 ? std::min(1.0, sum / total) : 0.0);
    Progress q = p;
    q.overall = last_;
    return user_(q);
  }
  // The stages that run once per atlas (BakeOptions::atlas_per "material").
  static bool perAtlas(std::string const& stage) {
    return stage == "charts" || stage == "tensors" || stage == "param" || stage == "pack" || stage == "budget" ||
           stage == "tune" || stage == "bake" || stage == "eval";
  }
  double endOf(std::string const& stage) const { return perAtlas(stage) ? part_hi_ : 1.0; }
  ProgressCallback user_;
  BakeOptions options_;
  double part_lo_ = 0, part_hi_ = 1;  // the current atlas's share of the per-atlas stages
  std::map<std::string, double> cost_;
  std::map<std::string, double> done_;  // per stage: the largest fraction reported (1 once left)
  std::string current_;
  double last_ = 0;
};

// Wraps the caller's callback so a stage reports its own fraction.
ProgressCallback stageProgress(ProgressCallback const& cb, std::string const& stage) {
  if (!cb) return {};
  return [cb, stage](Progress const& p) {
    Progress q = p;
    q.stage = stage;
    return cb(q);
  };
}

// Try i of n inside `stage` (the λ tries of tuning, the chart counts of a budget): a callback whose
// fractions in [lo, hi) of the try fill [i/n, (i+1)/n) of the stage, its messages prefixed by
// `label` (which must outlive it).
ProgressCallback tryProgress(ProgressCallback const& progress, char const* stage, size_t i, size_t n,
                             std::string const& label, double lo, double hi) {
  if (!progress) return {};
  return [&progress, stage, i, n, lo, hi, &label](Progress const& q) {
    double const f = lo + (hi - lo) * std::clamp(q.fraction, 0.0, 1.0);
    return progress({stage, (double(i) + f) / double(n), q.iteration, q.energy,
                     label + (q.message.empty() ? "" : ", " + q.message)});
  };
}

// BakeOptions::size, 512 when 0 (the size of a bake without a target SAE).
int fixedSize(BakeOptions const& o) { return o.size > 0 ? o.size : 512; }

// The seed of the tuning's SAE points: splitmix64's output function of seed + 1, so the points are
// not those of the reported measurement (seeded with `seed`) nor a shifted copy of them.
uint64_t tuneSeed(uint64_t seed) {
  uint64_t z = seed + 1 + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Least-squares texels chosen among the 8-bit levels (BakeOptions::rounding; at 16 bits the
// rounding error is 256 times smaller and nearest rounding is kept).
bool quantizeAware(BakeOptions const& o) { return o.bits == 8 && o.rounding == "aware"; }

// A normal signal stored in tangent space (BakeOptions::normal_space, docs/FORMAT.md §4).
bool tangentSpace(BakeOptions const& o, SignalEncoding const& encoding) {
  return o.normal_space == "tangent" && (encoding.kind == "normal" || encoding.kind == "normalmap");
}

// The material slot the texture fills (BakeOptions::material_slot), checked against the signal.
Result<GltfWriteOptions::Material> materialSlot(BakeOptions const& o, SignalSpec const& spec, int channels) {
  using M = GltfWriteOptions::Material;
  std::string const& slot = o.material_slot;
  bool const tangent = o.normal_space == "tangent";
  if (slot == "none") return M::kNone;
  auto refuse = [&](std::string const& why) {
    return invalidArgument("options.material_slot: '" + slot + "' " + why);
  };
  switch (spec.kind) {
    case SignalKind::kNormal:
      if (slot == "auto") return tangent ? M::kNormal : M::kNone;
      if (slot != "normal") return refuse("does not hold normals (normal or none)");
      if (!tangent) return refuse("needs a tangent-space map: glTF has no slot for object-space normals");
      return M::kNormal;
    case SignalKind::kColor:
    case SignalKind::kBaseColor:
    case SignalKind::kEmissive:
      if (slot == "auto") return spec.kind == SignalKind::kEmissive ? M::kEmissive : M::kBaseColor;
      if (slot == "base-color") return M::kBaseColor;
      if (slot == "emissive") return M::kEmissive;
      return refuse("does not hold a colour (base-color, emissive or none)");
    case SignalKind::kOrm:
      if (slot == "auto" || slot == "orm") return M::kOrm;
      if (slot == "occlusion") return M::kOcclusion;
      if (slot == "metallic-roughness") return M::kMetallicRoughness;
      return refuse("does not hold occlusion / roughness / metallic (orm, occlusion, metallic-roughness or none)");
    case SignalKind::kTexture:
      // Its values as stored: a colour slot would sRGB-encode what may be sRGB already.
      if (slot == "base-color" || slot == "emissive")
        return refuse("would encode texture:INDEX's stored values as sRGB once more; a colour is basecolor or emissive");
      break;
    case SignalKind::kAttribute:
      break;
  }
  std::string const has = "; " + spec.kindString() + " has " + std::to_string(channels);
  bool const known = channels >= 0;  // -1: not yet known, only the kind is checked
  if (slot == "auto") return M::kNone;
  if (slot == "normal") return refuse("holds normal signals only (--signal-kind normal)");
  if (slot == "occlusion") return M::kOcclusion;
  if (slot == "base-color") {
    if (known && channels < 3) return refuse("needs 3 or 4 channels (RGB or RGBA)" + has);
    return M::kBaseColor;
  }
  if (known && channels != 3) return refuse("needs 3 channels" + has);
  if (slot == "emissive") return M::kEmissive;
  if (slot == "metallic-roughness") return M::kMetallicRoughness;
  return M::kOrm;
}

// The option value of a slot (BakeOptions::material_slot), as report.json names it.
char const* materialSlotName(GltfWriteOptions::Material slot) {
  using M = GltfWriteOptions::Material;
  switch (slot) {
    case M::kNone: return "none";
    case M::kBaseColor: return "base-color";
    case M::kNormal: return "normal";
    case M::kOcclusion: return "occlusion";
    case M::kMetallicRoughness: return "metallic-roughness";
    case M::kOrm: return "orm";
    case M::kEmissive: return "emissive";
  }
  return "none";
}

// The reported measurement's points (seed `o.seed`); a tangent-space map decoded to object space.
SaeOptions evalOptions(BakeOptions const& o, SignalEncoding const& encoding) {
  SaeOptions eo;
  eo.seed = o.seed;
  eo.threads = o.threads;
  eo.tangent_space = tangentSpace(o, encoding);
  return eo;
}

TextureBakeOptions textureOptions(BakeOptions const& o, int size) {
  TextureBakeOptions bo;
  bo.width = bo.height = size;
  bo.gutter = o.gutter;
  bo.threads = o.threads;
  bo.max_size = std::max(o.max_size, 1);
  return bo;
}

// The SAE of the stored textures on `mesh`, face f reading pngs[face_texture[f]] (one texture, or
// one per atlas of a bake with one atlas per material), as `sigparam eval` measures it; *decoded,
// when given, keeps the decoded images (what the preview draws, not decoded again).
Result<SaeResult> measureStoredAtlases(std::vector<std::string> const& pngs, std::vector<int> const& face_texture,
                                       Mesh const& mesh, SignalEncoding const& encoding, Signal const& signal,
                                       SaeOptions const& so, ProgressCallback const& progress,
                                       std::string const& stage = "eval", std::vector<Image>* decoded = nullptr) {
  ProgressTicker tick(progress, stage);
  std::vector<Image> images;
  for (size_t i = 0; i < pngs.size(); ++i) {
    double const lo = 0.2 * double(i) / double(pngs.size()), hi = 0.2 * double(i + 1) / double(pngs.size());
    Result<Image> image =
        decodePng(pngs[i], int64_t(8192) * 8192, [&](double f) { return tick(lo + (hi - lo) * f, "decoding"); });
    if (!image && image.status().code() == StatusCode::kCancelled) return image.status();
    if (!image) return internalError("eval: the baked PNG does not decode: " + image.status().message());
    images.push_back(std::move(image).value());
  }
  std::vector<Image const*> textures;
  for (Image const& image : images) textures.push_back(&image);
  Result<SaeResult> m = measureSae(mesh, textures, face_texture, encoding, signal, so,
                                   [&](double f) { return tick(0.2 + 0.8 * f, "sampling"); });
  if (m && decoded) *decoded = std::move(images);
  return m;
}

// The SAE of what is stored: `png` decoded again, measured on `mesh`.
Result<SaeResult> measureStored(std::string const& png, Mesh const& mesh, SignalEncoding const& encoding,
                                Signal const& signal, SaeOptions const& so,
                                ProgressCallback const& progress = {}, std::string const& stage = "eval",
                                Image* decoded = nullptr) {
  std::vector<Image> images;
  Result<SaeResult> m = measureStoredAtlases({png}, std::vector<int>(size_t(mesh.numFaces()), 0), mesh, encoding,
                                             signal, so, progress, stage, decoded ? &images : nullptr);
  if (m && decoded) *decoded = std::move(images[0]);
  return m;
}

Result<LoadedMesh> loadInput(std::string const& bytes, std::string const& name, std::string const& dir,
                             std::string const& what, BakeOptions const& o, bool images = false) {
  if (bytes.empty()) return invalidArgument(what + ": empty input");
  MeshLoadOptions lo;
  lo.gltf.load_images = images;  // a signal read from the material's textures
  lo.allow_external_uris = false;
  lo.gltf.base_dir = dir;  // "" = self-contained bytes only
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

namespace {

// ---------------------------------------------------------------------------------- the stages
// Each stage is one function: it reads what earlier stages produced, reports its progress under its
// own stage name, returns kCancelled when the callback asks to stop, and adds its warnings to the
// report. bake() below only calls them in order and times them.

struct Inputs {
  LoadedMesh target;
  std::unique_ptr<LoadedMesh> high;  // null: the target's own attribute is the signal
  // A signal read from a material (SignalSpec::fromMaterial): its values, made once by signalStage
  // and drawn again by previewStage.
  std::shared_ptr<SurfaceValues const> material_values;
};

Result<Inputs> loadStage(BakeInputs const& in, BakeOptions const& o, bool from_material, BakeReport& rep) {
  bool const own = in.signal_bytes.empty();
  // The target's images: a signal read from its own material, or (--uv keep) textures the result
  // carries, where they can be read; else the result carries none.
  bool const images = own && from_material;
  Result<LoadedMesh> target = loadInput(in.mesh_bytes, in.mesh_name, in.mesh_dir, "mesh", o, images || o.uv == "keep");
  if (!target && !images && o.uv == "keep") {
    Result<LoadedMesh> bare = loadInput(in.mesh_bytes, in.mesh_name, in.mesh_dir, "mesh", o, false);
    if (bare) {
      rep.warnings.push_back("mesh: its images could not be read (" + target.status().message() +
                             "), so result.glb does not carry its textures");
      target = std::move(bare);
    }
  }
  if (!target) return target.status();
  if (target->mesh.numFaces() > o.max_faces) {
    return resourceExhausted("mesh: " + std::to_string(target->mesh.numFaces()) +
                             " faces exceed the limit of " + std::to_string(o.max_faces));
  }
  for (auto const& w : target->warnings) rep.warnings.push_back("mesh: " + w);
  Inputs out{std::move(target).value(), nullptr};
  if (!in.signal_bytes.empty()) {
    Result<LoadedMesh> h = loadInput(in.signal_bytes, in.signal_name, in.signal_dir, "signal", o, from_material);
    if (!h) return h.status();
    for (auto const& w : h->warnings) rep.warnings.push_back("signal: " + w);
    out.high = std::make_unique<LoadedMesh>(std::move(h).value());
  }
  return out;
}

Result<std::unique_ptr<Signal>> signalStage(Inputs const& inputs, SignalSpec const& spec, BakeOptions const& o,
                                            std::shared_ptr<SurfaceValues const>* material_values) {
  Mesh const& mesh = inputs.target.mesh;
  Result<std::unique_ptr<Signal>> s = internalError("no signal");
  if (spec.fromMaterial()) {  // read from the signal mesh's (or the target's own) glTF material
    // The decoded textures (12 B per texel, and the largest decoded once more in doubles on the way)
    // within the job's memory limit.
    // With several maps each decodes its own textures: the budget is shared.
    int64_t const max_pixels = (o.max_memory_bytes > 0 ? std::min(kMaxSourceTexturePixels, o.max_memory_bytes / 36)
                                                       : kMaxSourceTexturePixels) /
                               mapCount(o);
    Result<std::shared_ptr<SurfaceValues const>> values =
        makeMaterialValues(inputs.high ? *inputs.high : inputs.target, spec, max_pixels);
    if (!values) return Status(values.status().code(), "signal: " + values.status().message());
    *material_values = *values;
    SignalEncoding const enc = defaultEncoding(spec, 3);
    if (inputs.high) {
      s = makeShotSignal(mesh, inputs.high->mesh, *values, enc, *shootingOptions(o));
    } else {
      s = makeSurfaceSignal(*values, enc);
    }
  } else if (inputs.high) {
    s = makeShotSignal(mesh, inputs.high->mesh, spec, *shootingOptions(o));
  } else {
    s = makeVertexAttributeSignal(mesh, spec);
  }
  if (!s) return Status(s.status().code(), "signal: " + s.status().message());
  return s;
}

// How the target and its signal mesh pair up (report.json `pairing`, docs/FORMAT.md §5): the shot
// from kPairingPoints points of the target spread by area; a warning when more than 1 % of them find
// no hit within D, which a mismatched pair (another model as --signal, another scale or placement)
// shows long before its SAE does.
constexpr int64_t kPairingPoints = 50000;
constexpr double kPairingWarnShare = 0.01;

Status pairingStage(Mesh const& mesh, Signal const& signal, BakeOptions const& o, ProgressCallback const& progress,
                    BakeReport& rep) {
  if (!report(progress, {"signal", 0.5, 0, 0, "pairing"})) return cancelled("cancelled");
  Result<ShotStatistics> st = shotStatistics(signal, samplePointsByArea(mesh, kPairingPoints, o.seed), o.threads);
  if (!st) return st.status();
  BakeReport::Pairing p{o.max_distance, st->bound, st->points, st->missedShare(), st->distance_quantiles};
  if (p.missed_share > kPairingWarnShare) {
    char text[400];
    std::snprintf(text, sizeof text,
                  "signal: %.1f %% of %lld sample points found no surface of the signal mesh within the shot "
                  "bound D = %.4g (--max-distance %s) and took the closest point instead; shot distances: "
                  "median %.4g, 90 %% %.4g, 99 %% %.4g, max %.4g. Is the signal mesh this target's "
                  "high-resolution version, in the same place and scale?",
                  100 * p.missed_share, static_cast<long long>(p.points), p.max_distance, o.max_distance.c_str(),
                  p.distance_quantiles[0], p.distance_quantiles[1], p.distance_quantiles[2], p.distance_quantiles[3]);
    rep.warnings.push_back(text);
  }
  rep.pairing = std::move(p);
  return Status::ok();
}

// max_charts: SegmentOptions::max_charts of automatic charts (0: its default).
Result<ChartSet> chartStage(Mesh const& mesh, Signal const& signal, BakeOptions const& o,
                            ProgressCallback const& progress, int max_charts = 0) {
  if (o.uv != "optimize") return chartsFromUvIslands(mesh);  // the islands as they are, disks or not
  if (o.charts == "auto") {
    SegmentOptions so;
    if (max_charts > 0) so.max_charts = max_charts;
    return segmentCharts(mesh, &signal, so, stageProgress(progress, "charts"));
  }
  if (o.charts == "components") return makeDisks(mesh, chartsFromComponents(mesh));
  Result<ChartSet> c = o.charts == "uv"
                           ? chartsFromUvIslands(mesh)
                           : chartsFromAttribute(mesh, o.charts.substr(std::string("attribute:").size()));
  if (!c) return c.status();
  return makeDisks(mesh, *c);
}

// shot: the signal is shot from a signal mesh (the fit level: kBakeShotFitLevels from
// kBakeShotFitLevelsMinFaces faces of `mesh` on).
Result<FaceTensors> tensorStage(Mesh const& mesh, Signal const& signal, bool shot, BakeOptions const& o,
                                ProgressCallback const& progress) {
  TensorOptions to;
  to.threads = o.threads;
  // The paper fits each quadratic to the 15 nearest subvertices. Shot signals are piecewise linear
  // with kinks at the high-resolution mesh's edges (and jumps where rays switch sheets), and a
  // 15-point fit amplifies those into large spurious Hessians, which the linear metric then spends
  // texels on. 40 points (still within the face and its three neighbours) measured better on the
  // bundled models: docs/RESULTS.md, "Fit size".
  to.fit_points = kBakeFitPoints;
  if (shot && mesh.numFaces() >= kBakeShotFitLevelsMinFaces) to.fit_levels = kBakeShotFitLevels;
  // The least-squares texels' quadrature then reads the samples where a face needs no finer one
  // (LsqTexelOptions::lattice, bakePng) instead of evaluating its own points.
  to.keep_samples = keepsLatticeSamples(o, mesh.numFaces(), signal.channels(), shot);
  return computeFaceTensors(mesh, signal, to, stageProgress(progress, "tensors"));
}

// Several maps seen as one signal (the segmentation's features): the maps' channels side by side.
// The segmentation divides each channel by its range (charts/segment.h), so no map dominates by
// its units.
class ConcatenatedSignal final : public Signal {
 public:
  explicit ConcatenatedSignal(std::vector<Signal const*> parts) : parts_(std::move(parts)) {
    for (Signal const* p : parts_) {
      SignalEncoding const e = p->encoding();
      encoding_.lo.insert(encoding_.lo.end(), e.lo.begin(), e.lo.end());
      encoding_.hi.insert(encoding_.hi.end(), e.hi.begin(), e.hi.end());
      channels_ += p->channels();
    }
    encoding_.kind = "attribute:maps";
  }
  int channels() const override { return channels_; }
  void evaluate(SurfacePoint const& p, double* out) const override {
    for (Signal const* part : parts_) {
      part->evaluate(p, out);
      out += part->channels();
    }
  }
  void evaluateMany(std::vector<SurfacePoint> const& points, Eigen::MatrixXd& out) const override {
    out.resize(static_cast<Eigen::Index>(points.size()), channels_);
    Eigen::Index column = 0;
    for (Signal const* part : parts_) {
      Eigen::MatrixXd values;
      part->evaluateMany(points, values);
      out.middleCols(column, part->channels()) = values;
      column += part->channels();
    }
  }
  SignalEncoding encoding() const override { return encoding_; }

 private:
  std::vector<Signal const*> parts_;
  SignalEncoding encoding_;
  int channels_ = 0;
};

// A map's energy at the isometric map (J = identity: Q = I), in the optimized metric: Σ welsum(H̃)/4
// (linear) or Σ tr(IMT) (constant); 0 for the stretch metric, which has no signal.
double isometricEnergy(FaceTensors const& t, Metric metric) {
  double e = 0;
  for (int f = 0; f < t.numFaces(); ++f) {
    if (metric == Metric::kLinear) e += welsum(t.htilde[f]) / 4;
    if (metric == Metric::kConstant) e += t.imt[f].trace();
  }
  return e;
}

// The tensors of the maps' weighted sum: H̃ and IMT summed with the weights, the edge gradients of
// every map side by side, scaled by √weight (the kink term is quadratic in them). Geometry (X,
// area) is the mesh's, the same in every map's tensors.
FaceTensors combinedTensors(std::vector<FaceTensors> const& maps, std::vector<double> const& weights) {
  FaceTensors out;
  out.X = maps[0].X;
  out.area = maps[0].area;
  int const nf = maps[0].numFaces();
  out.htilde.assign(nf, Eigen::Matrix3d::Zero());
  out.imt.assign(nf, Eigen::Matrix2d::Zero());
  bool edges = true;
  for (size_t m = 0; m < maps.size(); ++m) {
    for (int f = 0; f < nf; ++f) {
      out.htilde[f] += weights[m] * maps[m].htilde[f];
      out.imt[f] += weights[m] * maps[m].imt[f];
    }
    out.channels += maps[m].channels;
    edges = edges && maps[m].hasEdgeGradients();
  }
  if (edges) {
    out.edge_gradient.resize(3 * static_cast<Eigen::Index>(nf) * out.channels, 2);
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) {
        Eigen::Index row = (3 * static_cast<Eigen::Index>(f) + k) * out.channels;
        for (size_t m = 0; m < maps.size(); ++m) {
          out.edge_gradient.middleRows(row, maps[m].channels) = std::sqrt(weights[m]) * maps[m].edgeGradient(f, k);
          row += maps[m].channels;
        }
      }
  } else {
    out.channels = 0;
  }
  return out;
}

// The charts, their tensors and the parameterization every later stage packs, bakes and measures.
struct Parameterized {
  Mesh const& mesh;
  ChartSet const& charts;
  FaceTensors const& tensors;
  Metric metric;
  std::vector<int> all_faces;
  int threads = 1;
  SurfaceValues const* values = nullptr;  // the first map's, when read from a material (supersampling)
  // What the memory checks of a size search count (pipeline/memory_estimate.h): the whole target's
  // faces and the number of atlases (one per material), whichever atlas this is.
  int64_t whole_faces = 0;
  int atlases = 1;
  double quantization = 0;  // quantizationVariance of the first map's stored texels (with several maps
                            // it goes with the combined tensors: only the budget's ranking uses it,
                            // as --target-sae does not combine with maps)
};

// The mean squared error of rounding a texel to `bits` bits, summed over the channels (a uniform
// error of one step: step²/12 each; for sRGB-encoded colour the step of the encoded value).
double quantizationVariance(SignalEncoding const& e, int bits) {
  double const levels = std::ldexp(1.0, bits) - 1;
  double v = 0;
  for (size_t c = 0; c < e.lo.size() && c < e.hi.size(); ++c) {
    double const step = (e.hi[c] - e.lo[c]) / levels;
    v += step * step / 12;
  }
  return v;
}

// The reported prediction of an atlas: the fitted model's (metric/energy.h modelledSae), the
// Taylor term alone and with kinks, and the model's terms.
void setPrediction(BakeReport::Sae& sae, SaePrediction const& p, bool least_squares, double quantization) {
  sae.predicted = modelledSae(p, least_squares, quantization);
  sae.predicted_taylor = p.rms;
  sae.predicted_with_kinks = p.rms_with_kinks;
  sae.terms = {{"taylor", p.integrated_squared_error}, {"kink", p.kink}, {"hot", p.hot},
               {"border", p.border}, {"quantization", quantization * p.area}, {"area", p.area}};
}

// The supersampling of a map's covered texels (BakeOptions::supersample): the option when given,
// else, for values read from textures, from r = the square root of the ratio of the source's texels
// per unit area to the atlas's at `size`: with least-squares texels ceil(r) (1..4: more quadrature
// points never raised the SAE), with point texels 4 only where r >= 3.5 and 1 otherwise (a box
// filter blurs what the texels could still hold: +6 to +18 % SAE at r ≈ 2–3, −1.6 to −16 % at r >= 4;
// docs/RESULTS.md "Supersampling textured sources"); 1 for other signals.
// `target`: the atlas's texels per unit of surface (SizedAtlas::texels_per_area).
int supersampleFactor(BakeOptions const& o, SurfaceValues const* values, double target, int size) {
  if (o.supersample > 0) return o.supersample;
  if (!values || !(values->texelsPerArea() > 0)) return 1;
  if (!(target > 0) || !std::isfinite(target)) return 1;
  double const r = std::sqrt(values->texelsPerArea() / target);
  if (!leastSquaresTexels(o, size)) return r >= 3.5 ? 4 : 1;
  return static_cast<int>(std::clamp(std::ceil(r), 1.0, 4.0));
}

Result<ParameterizedCharts> paramStage(Parameterized const& p, double stretch_fraction,
                                       ProgressCallback const& progress) {
  AtlasBuildOptions ao;
  ao.metric = p.metric;
  ao.stretch_fraction = stretch_fraction;
  ao.threads = p.threads;
  return parameterizeCharts(p.mesh, p.charts, p.tensors, ao, progress);
}

// --uv keep / repack: the target's own islands with their UVs, weighted for packing by their signal
// error (atlas/atlas.h chartsAsLaidOut), instead of parameterizing charts.
Result<ParameterizedCharts> laidOutStage(Parameterized const& p, std::string const& uv, ProgressCallback const& progress) {
  if (!report(progress, {"param", 0, 0, 0, std::to_string(p.charts.count) + " UV islands as laid out"}))
    return cancelled("cancelled");
  Result<ParameterizedCharts> r = chartsAsLaidOut(p.mesh, p.charts, p.tensors, p.metric, 0.05, uv == "repack");
  if (!r) return Status(r.status().code(), "mesh: --uv: " + r.status().message());
  if (!report(progress, {"param", 1, 0, 0, ""})) return cancelled("cancelled");
  return r;
}

// --uv keep: every referenced TEXCOORD_0 finite and in [0, 1] (one texture covers [0, 1]² once).
Status checkKeptUvs(Mesh const& mesh) {
  int64_t outside = 0, non_finite = 0;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY), hi = Eigen::Vector2d::Constant(-INFINITY);
  std::vector<char> seen(static_cast<size_t>(mesh.numVertices()), 0);
  constexpr double kTolerance = 1e-6;  // as the atlas check (eval/atlas_check.h)
  for (int f = 0; f < mesh.numFaces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      int const v = mesh.F(f, k);
      if (seen[v]) continue;
      seen[v] = 1;
      Eigen::Vector2d const uv = mesh.UV.row(v).transpose();
      if (!uv.allFinite()) {
        ++non_finite;
        continue;
      }
      lo = lo.cwiseMin(uv);
      hi = hi.cwiseMax(uv);
      if ((uv.array() < -kTolerance).any() || (uv.array() > 1 + kTolerance).any()) ++outside;
    }
  }
  if (non_finite > 0)
    return invalidArgument("mesh: --uv keep: " + std::to_string(non_finite) + " vertices have a non-finite TEXCOORD_0");
  if (outside > 0) {
    char text[400];
    std::snprintf(text, sizeof text,
                  "mesh: --uv keep: %lld vertices have TEXCOORD_0 outside [0, 1] (u %.4g..%.4g, v %.4g..%.4g); the "
                  "baked texture covers [0, 1]² once, so tiled or offset UVs cannot be kept: --uv repack lays the "
                  "islands out again in [0, 1]², --uv optimize makes new ones",
                  static_cast<long long>(outside), lo.x(), hi.x(), lo.y(), hi.y());
    return invalidArgument(text);
  }
  return Status::ok();
}

// NORMAL (VEC3, unit) and TANGENT (VEC4, unit xyz orthogonal to it, w = ±1) on every vertex, as
// glTF requires of a mesh's own frames (to float32 rounding).
bool validFrames(Mesh const& m) {
  auto n = m.attributes.find("NORMAL");
  auto t = m.attributes.find("TANGENT");
  if (n == m.attributes.end() || t == m.attributes.end() || n->second.cols() != 3 || t->second.cols() != 4 ||
      n->second.rows() != m.numVertices() || t->second.rows() != m.numVertices())
    return false;
  for (int v = 0; v < m.numVertices(); ++v) {
    Eigen::Vector3d const nv = n->second.row(v).transpose(), tv = t->second.row(v).head<3>().transpose();
    double const w = t->second(v, 3);
    if (!nv.allFinite() || !tv.allFinite() || std::abs(nv.norm() - 1) > 1e-3 || std::abs(tv.norm() - 1) > 1e-3 ||
        std::abs(nv.dot(tv)) > 1e-3 || (w != 1 && w != -1))
      return false;
  }
  return true;
}

// An atlas packed at one size, with its predicted SAE.
struct SizedAtlas {
  int size = 0;
  AtlasResult atlas;
  SaePrediction predicted;
  double texels_per_area = 0;  // size² × Σ |UV area| / Σ 3-D area: what supersampleFactor compares
  double modelled = 0;         // modelledSae of `predicted`: what the size search and the budget compare
};

Result<SizedAtlas> packAt(Parameterized const& p, ParameterizedCharts const& param, int size,
                          BakeOptions const& o, ProgressCallback const& progress) {
  Result<AtlasResult> atlas = internalError("no atlas");
  if (o.uv == "keep") {  // the target's UVs as they are (checkKeptUvs)
    AtlasResult kept;
    kept.mesh = p.mesh;
    kept.rotation.assign(param.charts.size(), 0);
    atlas = std::move(kept);
  } else {
    atlas = packAtlas(p.mesh, param, size, size, o.gutter, progress, o.threads, bilinearGutters(o, size));
  }
  if (!atlas) return atlas.status();
  // Every result carries NORMAL and TANGENT (docs/FORMAT.md §7.1); the frame follows the packed UVs,
  // or under --uv keep is the target's own where it has a valid one (its normal maps were made in it).
  if (!(o.uv == "keep" && validFrames(atlas->mesh))) {
    Result<Mesh> framed = withTangentFrames(atlas->mesh);
    if (!framed) return framed.status();
    atlas->mesh = std::move(framed).value();
  }
  SaePrediction const predicted = predictedSae(p.tensors, atlas->mesh, p.all_faces, size, size);
  double uv = 0, area = 0;
  for (int f = 0; f < atlas->mesh.numFaces(); ++f) {
    uv += std::abs(faceUvEdges(atlas->mesh, f).determinant()) / 2;
    area += p.tensors.area[f];  // the atlas's faces are the mesh's, in order
  }
  double const density = area > 0 ? double(size) * size * uv / area : 0;
  return SizedAtlas{size, std::move(atlas).value(), predicted, density,
                    modelledSae(predicted, leastSquaresTexels(o, size), p.quantization)};
}

// A doubling that lowers the measured or the predicted SAE by less than this factor stops
// --target-sae's search: the error is then dominated by something more texels do not fix (8-bit
// quantization, a signal discontinuity), and going on to max_size would only cost time and memory.
constexpr double kMinGainPerDoubling = 1.3;

// The prediction is within this factor of the measurement on most bakes of the bundled models at
// 256-1024 (docs/RESULTS.md, "A prediction to trust"): the size search starts from the smallest
// size whose prediction is at most this factor above the target, so that an overestimate does not
// give a larger texture than needed (bakeStage steps up when the measurement misses).
constexpr double kPredictionBand = 1.3;

// The size: BakeOptions::size (512 when 0), or with a target SAE the smallest power of two from 64
// whose predicted SAE is within kPredictionBand of it. The search also stops where a doubling is
// predicted to gain less than kMinGainPerDoubling (the prediction nears its floor, the rounding of
// the stored bits), and the bake steps up from there while the measurement still gains.
Result<SizedAtlas> packStage(Parameterized const& p, ParameterizedCharts const& param, int64_t source_faces,
                             BakeOptions const& o, ProgressCallback const& progress,
                             BakeReport& rep) {
  if (o.target_sae <= 0) return packAt(p, param, fixedSize(o), o, stageProgress(progress, "pack"));
  Result<SizedAtlas> sized = internalError("no atlas");
  for (int size = 64; size <= o.max_size; size *= 2) {
    if (size > 64 && !checkBakeMemory(p.whole_faces, source_faces, size, o, p.atlases)) {
      rep.warnings.push_back("target SAE: the memory limit per job stops the size search at " +
                             std::to_string(size / 2));
      return sized;
    }
    if (!report(progress, {"pack", 0, 0, 0, "trying " + std::to_string(size)})) return cancelled("cancelled");
    Result<SizedAtlas> next = packAt(p, param, size, o, stageProgress(progress, "pack"));
    if (!next) return next.status();
    if (size > 64 && next->modelled * kMinGainPerDoubling > sized->modelled) {
      rep.warnings.push_back("target SAE: doubling the size to " + std::to_string(size) +
                             " is predicted to lower the SAE by less than 1.3x; the bake starts at " +
                             std::to_string(size / 2));
      return sized;
    }
    sized = std::move(next);
    if (sized->modelled <= kPredictionBand * o.target_sae) return sized;
    if (size > o.max_size / 2) break;
  }
  rep.warnings.push_back("target SAE is not predicted to be met within max_size " +
                            std::to_string(o.max_size));
  return sized;
}

// ------------------------------------------------------------------------------------ chart budget
// BakeOptions::chart_count "budget": the caps on the segmentation's charts (SegmentOptions::
// max_charts, 64 by default) tried after the default, in order. The search stops at the first cap
// predicted more than kChartBudgetStop above the best so far (on the bundled models the predicted
// SAE falls, not always steadily, then rises quickly as the cap goes down: docs/RESULTS.md "A chart
// count that fits the budget").
constexpr int kChartBudgetCaps[] = {48, 32, 24, 16, 12, 8};
constexpr double kChartBudgetStop = 1.3;

// One chart count's atlas.
struct ChartCandidate {
  ChartSet charts;
  ParameterizedCharts param;
  SizedAtlas sized;
};

// Segments `mesh` (for `segment_signal`, what chartStage segmented) under each cap of
// kChartBudgetCaps, parameterizes and packs it at `size`, and returns the candidate with the lowest
// predicted SAE (modelledSae) when it is below the default segmentation's (`fallback`: its atlas at
// that size, or null when it could not be packed there, fallback_error saying why). Each try is
// listed in rep.chart_budget. A cap that gives the same charts as the try before is skipped; one
// that cannot be segmented, parameterized or packed is listed with its error. Progress: stage
// "budget".
Result<std::optional<ChartCandidate>> budgetStage(Mesh const& mesh, Signal const& segment_signal, Parameterized const& p,
                                                  SizedAtlas const* fallback, std::string const& fallback_error, int size,
                                                  BakeOptions const& o, ProgressCallback const& progress,
                                                  BakeReport& rep) {
  double const inf = std::numeric_limits<double>::infinity();
  size_t chosen = rep.chart_budget.size();
  rep.chart_budget.push_back({SegmentOptions{}.max_charts, p.charts.count, fallback ? fallback->modelled : inf,
                              fallback_error});
  double best = fallback ? fallback->modelled : inf;
  std::vector<int> previous_labels = p.charts.face_chart;
  std::optional<ChartCandidate> winner;
  // Each connected part is at least one chart: with one chart per part there is nothing to merge.
  size_t const n = p.charts.count > chartsFromComponents(mesh).count ? std::size(kChartBudgetCaps) : 0;
  for (size_t i = 0; i < n; ++i) {
    int const cap = kChartBudgetCaps[i];
    std::string const label = "at most " + std::to_string(cap) + " charts before disk splitting";
    auto slice = [&](double lo, double hi) { return tryProgress(progress, "budget", i, n, label, lo, hi); };
    if (!report(progress, {"budget", double(i) / n, 0, 0, label})) return cancelled("cancelled");
    Result<ChartSet> charts = chartStage(mesh, segment_signal, o, slice(0.0, 0.3), cap);
    if (!charts) {
      if (charts.status().code() == StatusCode::kCancelled) return charts.status();
      rep.chart_budget.push_back({cap, 0, inf, charts.status().toString()});
      continue;
    }
    if (charts->face_chart == previous_labels) continue;  // the segmentation stopped below the cap
    previous_labels = charts->face_chart;
    Parameterized const pc{p.mesh, *charts, p.tensors, p.metric, p.all_faces, p.threads, p.values,
                           p.whole_faces, p.atlases, p.quantization};
    Result<ParameterizedCharts> param = paramStage(pc, o.stretch_fraction, slice(0.3, 0.9));
    Result<SizedAtlas> sized = param ? packAt(pc, *param, size, o, slice(0.9, 1.0)) : Result<SizedAtlas>(param.status());
    if (!sized) {
      if (sized.status().code() == StatusCode::kCancelled) return sized.status();
      rep.chart_budget.push_back({cap, charts->count, inf, sized.status().toString()});
      continue;
    }
    double const predicted = sized->modelled;
    rep.chart_budget.push_back({cap, charts->count, predicted, ""});
    if (predicted < best) {
      best = predicted;
      chosen = rep.chart_budget.size() - 1;
      winner = ChartCandidate{std::move(charts).value(), std::move(param).value(), std::move(sized).value()};
    }
    if (predicted > kChartBudgetStop * best) break;
  }
  rep.chart_budget[chosen].chosen = winner || fallback;
  return winner;
}

// An atlas's texture as stored (PNG), and the SAE of the stored texture.
struct BakedAtlas {
  SizedAtlas atlas;
  std::string png;
  SaeResult sae;
  Image stored;  // png decoded (by the measurement)
};

// lattice: the signal's samples at the tensors' lattice (FaceTensors::samples), or null; the
// least-squares texels' quadrature takes them where it may (LsqTexelOptions::lattice).
Result<std::string> bakePng(SizedAtlas const& a, Signal const& signal, SignalEncoding const& encoding,
                            BakeOptions const& o, ProgressCallback const& progress, int supersample,
                            LatticeSamples const* lattice) {
  // The texture's share of the stage: 90 % (least-squares texels: half of it), its PNG encoding the rest.
  bool const lsq = leastSquaresTexels(o, a.size);
  auto part = [&progress](double lo, double hi) -> ProgressCallback {
    if (!progress) return {};
    return [&progress, lo, hi](Progress const& p) {
      Progress q = p;
      q.fraction = lo + (hi - lo) * p.fraction;
      return progress(q);
    };
  };
  std::unique_ptr<Signal> tangent;
  if (tangentSpace(o, encoding)) tangent = makeTangentSpaceSignal(signal, a.atlas.mesh, o.threads);
  Signal const& stored = tangent ? *tangent : signal;  // what the texels hold
  TextureBakeOptions to = textureOptions(o, a.size);
  to.supersample = supersample;
  Result<Image> image = bakeTexture(a.atlas.mesh, stored, encoding, to, part(0, lsq ? 0.45 : 0.9));
  if (!image) return image.status();
  if (lsq) {
    // The solve reads the samples at the lattice's points; the point samples above and every other
    // point are the signal's own.
    // (Not when supersampled: a lattice face then has fewer points per texel than the box filter.)
    std::unique_ptr<Signal> const cached = lattice && supersample == 1 ? makeLatticeSignal(signal, *lattice) : nullptr;
    std::unique_ptr<Signal> cached_tangent;
    if (cached && tangent) cached_tangent = makeTangentSpaceSignal(*cached, a.atlas.mesh, o.threads);
    Signal const& solved = cached_tangent ? *cached_tangent : cached ? *cached : stored;
    LsqTexelOptions lo;
    lo.threads = o.threads;
    lo.lattice = cached ? lattice->N : 0;
    // Supersampling: as many quadrature points per texel as the box filter has.
    lo.points_per_texel = std::max(lo.points_per_texel, double(supersample * supersample));
    lo.quantize_bits = quantizeAware(o) ? o.bits : 0;
    lo.smooth_shared = o.uv != "optimize";  // an artist's layout may stack islands
    if (Status s = solveLeastSquaresTexels(a.atlas.mesh, solved, encoding, *image, lo, part(0.45, 0.9)); !s) return s;
  }
  ProgressTicker tick(progress, "bake");
  return encodePng(*image, o.bits, [&](double f) { return tick(0.9 + 0.1 * f, "encoding the PNG"); }, o.threads);
}

// λ chosen by measured SAE at the packed size (BakeOptions::tune_stretch_fraction): every λ of
// kTuneStretchFractions is parameterized (the default's parameterization is reused), packed, checked,
// baked and measured on kTuneSamples points of another seed; the lowest wins. *param and *sized
// become the winner's; returns the winner's PNG ("" when no try could be baked).
Result<std::string> tuneStage(Parameterized const& p, ParameterizedCharts& param, SizedAtlas& sized,
                              Signal const& signal, LatticeSamples const* lattice, SignalEncoding const& encoding,
                              BakeOptions const& o, ProgressCallback const& progress,
                              BakeReport& rep) {
  SaeOptions so;
  so.samples = kTuneSamples;
  so.seed = tuneSeed(o.seed);  // not the reported measurement's points
  so.threads = o.threads;
  so.tangent_space = tangentSpace(o, encoding);
  AtlasCheckOptions tco;
  tco.threads = o.threads;
  size_t const n = std::size(kTuneStretchFractions);
  double const default_lambda = param.stretch_fraction;
  double best_rms = std::numeric_limits<double>::infinity();
  double best_lambda = -1;
  std::optional<ParameterizedCharts> best_param;  // empty while the best is the default λ's
  std::optional<SizedAtlas> best_atlas;
  std::string best_png;
  rep.tuned = true;
  rep.tune_samples = kTuneSamples;
  for (size_t i = 0; i < n; ++i) {
    double const lambda = kTuneStretchFractions[i];
    char text[64];
    std::snprintf(text, sizeof text, "stretch fraction %g", lambda);
    std::string const label = text;
    // Progress of try i: its param, pack and bake fill slices of [i/n, (i+1)/n).
    auto slice = [&](double lo, double hi) { return tryProgress(progress, "tune", i, n, label, lo, hi); };
    if (!report(progress, {"tune", double(i) / n, 0, 0, label})) return cancelled("cancelled");
    // One λ that cannot be baked is skipped (the others, and the default, may still be fine); a
    // cancellation ends the bake.
    auto skip = [&](Status const& s) {
      rep.warnings.push_back("tune: " + label + " skipped: " + s.toString());
      rep.tune_tries.push_back({lambda, std::nullopt, s.toString()});
    };
    Result<ParameterizedCharts> computed = internalError("unused");
    ParameterizedCharts const* try_param = &param;  // the default λ's parameterization exists already
    if (lambda != default_lambda) {
      computed = paramStage(p, lambda, slice(0.0, 0.5));
      if (!computed) {
        if (computed.status().code() == StatusCode::kCancelled) return computed.status();
        skip(computed.status());
        continue;
      }
      try_param = &*computed;
    }
    Result<SizedAtlas> a = packAt(p, *try_param, sized.size, o, slice(0.5, 0.7));
    if (!a) {
      if (a.status().code() == StatusCode::kCancelled) return a.status();
      skip(a.status());
      continue;
    }
    Result<AtlasCheck> checked = checkAtlasWithProgress(a->atlas.mesh, a->size, a->size, tco,
                                                        [&](double) { return report(progress, {"tune", double(i) / n, 0, 0, label}); });
    if (!checked) return checked.status();
    if (AtlasCheck const& ck = *checked; !ck.valid()) {
      skip(internalError("atlas check failed: " + std::to_string(ck.flipped_triangles) +
                         " flipped triangles, " + std::to_string(ck.overlapping_texels) +
                         " overlapping texels"));
      continue;
    }
    Result<std::string> encoded =
        bakePng(*a, signal, encoding, o, slice(0.7, 0.9), supersampleFactor(o, p.values, a->texels_per_area, a->size),
                lattice);
    if (!encoded) {
      if (encoded.status().code() == StatusCode::kCancelled) return encoded.status();
      skip(encoded.status());
      continue;
    }
    Result<SaeResult> m = measureStored(*encoded, a->atlas.mesh, encoding, signal, so, slice(0.9, 1.0));
    if (!m && m.status().code() == StatusCode::kCancelled) return m.status();
    if (!m) return m.status();
    rep.tune_tries.push_back({lambda, m->rms, ""});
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
    rep.warnings.push_back("tune: no stretch fraction could be baked; kept the default");
    return std::string();
  }
  if (best_lambda != default_lambda) param = std::move(*best_param);
  sized = std::move(*best_atlas);
  return best_png;
}

// Bakes the atlas (or keeps `png` when the tuning already baked it), measures what is stored, and
// with a target SAE steps one size up while the measurement misses it (up to max_size, and while a
// doubling pays). The prediction is a fit (metric/energy.h modelledSae), within 30 % on most bakes
// of the bundled models but further off elsewhere (docs/RESULTS.md, "A prediction to trust").
Result<BakedAtlas> bakeStage(Parameterized const& p, ParameterizedCharts const& param, SizedAtlas sized,
                             std::string png, Signal const& signal, LatticeSamples const* lattice,
                             SignalEncoding const& encoding,
                             int64_t source_faces, BakeOptions const& o, ProgressCallback const& progress,
                             StageTimer& timer, BakeReport& rep) {
  bool const by_target = o.target_sae > 0;
  double previous_rms = 0;
  for (;;) {
    int const size = sized.size;
    if (!report(progress, {"bake", 0, 0, 0, std::to_string(size) + "x" + std::to_string(size)})) {
      return cancelled("cancelled");
    }
    if (png.empty()) {
      Result<std::string> encoded = bakePng(sized, signal, encoding, o, stageProgress(progress, "bake"),
                                            supersampleFactor(o, p.values, sized.texels_per_area, sized.size), lattice);
      if (!encoded) return encoded.status();
      png = std::move(encoded).value();
    }
    timer.lap("bake");

    // Measure what is stored: the PNG decoded again.
    if (!report(progress, {"eval", 0, 0, 0, ""})) return cancelled("cancelled");
    Image stored;
    Result<SaeResult> m = measureStored(png, sized.atlas.mesh, encoding, signal, evalOptions(o, encoding), progress, "eval",
                                        o.preview ? &stored : nullptr);  // kept for the preview only
    if (!m) return m.status();
    timer.lap("eval");
    rep.sae.baked_sizes.push_back(size);
    bool last = !by_target || m->rms <= o.target_sae || size > o.max_size / 2;
    if (!last && rep.sae.baked_sizes.size() > 1 && m->rms * kMinGainPerDoubling > previous_rms) {
      rep.warnings.push_back("doubling the size to " + std::to_string(size) +
                             " lowered the measured SAE by less than 1.3x; stopped there");
      last = true;
    }
    if (!last && !checkBakeMemory(p.whole_faces, source_faces, size * 2, o, p.atlases)) {
      rep.warnings.push_back("target SAE: the memory limit per job stops the size at " + std::to_string(size));
      last = true;
    }
    if (last) {
      if (by_target && m->rms > o.target_sae) {
        rep.warnings.push_back("measured SAE " + std::to_string(m->rms) + " misses the target " +
                                  std::to_string(o.target_sae));
      }
      return BakedAtlas{std::move(sized), std::move(png), *m, std::move(stored)};
    }
    previous_rms = m->rms;
    png.clear();  // a new atlas: bake again
    Result<SizedAtlas> bigger = packAt(p, param, size * 2, o, stageProgress(progress, "pack"));
    if (!bigger) return bigger.status();
    sized = std::move(bigger).value();
    timer.lap("pack");
  }
}

// One map of a bake (BakeOptions::maps; a bake of one map has one).
struct MapState {
  SignalSpec spec;
  std::unique_ptr<Signal> signal;
  bool shot = false;  // shot from a signal mesh (else the target's own attribute or material)
  std::shared_ptr<SurfaceValues const> values;  // a signal read from a material: its values
  SignalEncoding encoding;
  GltfWriteOptions::Material slot = GltfWriteOptions::Material::kNone;
  std::string texture;  // its artifact's name
  std::string png;      // its stored texture
};

// One material's atlas of several (BakeOptions::atlas_per "material").
struct MaterialAtlas {
  int material = -1;                  // the input's material index, -1: the primitives without one
  std::vector<int> faces;             // its faces of the target, in order
  std::vector<std::string> textures;  // per map: its artifact's name
  std::vector<std::string> pngs;      // per map: its stored texture
};

// result.glb: the atlas mesh with the signal's encoding in asset.extras (with several maps,
// asset.extras.signal is the first map's and asset.extras.maps lists every map's); for glTF input
// written back into its node hierarchy (atlas mesh faces are the input's, in order, with
// face_primitive). With one atlas per material (`atlases` not empty) each output material's slots
// name its own atlas's textures, and asset.extras says so (atlas_per, slot) instead of naming one.
Result<std::string> writeStage(Mesh const& atlas_mesh, LoadedMesh const& target, std::vector<MapState> const& maps,
                               std::vector<MaterialAtlas> const& atlases, BakeOptions const& o, BakeReport& rep) {
  using M = GltfWriteOptions::Material;
  GltfWriteOptions wo;
  nlohmann::json extras;
  std::vector<M> filled;
  int image = 0;  // the next image of result.glb
  for (MaterialAtlas const& a : atlases) {
    GltfWriteOptions::MaterialTextures own{a.material, {}};
    for (size_t i = 0; i < maps.size(); ++i)
      own.textures.push_back({maps[i].slot, a.textures[i], o.external_textures ? std::string() : a.pngs[i]});
    wo.material_textures.push_back(std::move(own));
  }
  for (MapState const& m : maps) {
    SignalStorage storage;
    if (atlases.empty()) storage.texture = m.texture;
    if (m.spec.kind == SignalKind::kNormal) storage.normal_space = tangentSpace(o, m.encoding) ? "tangent" : "object";
    if (!atlases.empty()) {  // every map has a slot (validateBakeOptions)
      filled.push_back(m.slot);
      storage.slot = materialSlotName(m.slot);
      storage.atlas_per = "material";
    } else if (m.slot != M::kNone) {
      filled.push_back(m.slot);
      std::string const embedded = o.external_textures ? std::string() : m.png;
      if (!o.external_textures) storage.image = image;
      if (image == 0) {
        wo.material = m.slot;
        wo.texture_uri = m.texture;
        wo.embedded_png = embedded;
      } else {
        wo.more_textures.push_back({m.slot, m.texture, embedded});
      }
      ++image;
    }
    if (rep.pairing) storage.max_distance = rep.pairing->max_distance;
    nlohmann::json const one = nlohmann::json::parse(writeSignalExtras(m.spec, m.encoding, storage));
    if (extras.is_null()) extras = one;
    if (maps.size() > 1) extras["maps"].push_back(one["signal"]);
  }
  wo.asset_extras_json = extras.dump();
  // The input's materials, without the textures that map its old UVs; under --uv keep with the
  // textures the bake does not replace, which still fit the kept UVs.
  std::optional<KeptTextures> carry;
  if (o.uv == "keep") carry = keptTextures(target);
  KeptMaterials kept = keptMaterials(target.materials.materials_json, filled, o.uv == "keep", carry ? &*carry : nullptr);
  for (std::string const& w : kept.warnings) rep.warnings.push_back("result.glb: " + w);
  wo.input_materials = std::move(kept.materials);
  wo.carried_textures = carriedTextures(target, kept.textures);
  // glTF multiplies the base colour by COLOR_0: a result whose texture is the base colour keeps the
  // target's colours as _COLOR_0 (data, not drawn; what eval compares a colour bake with).
  Mesh const* written = &atlas_mesh;
  Mesh renamed;
  if (std::find(filled.begin(), filled.end(), M::kBaseColor) != filled.end() && atlas_mesh.hasAttribute("COLOR_0")) {
    renamed = atlas_mesh;
    if (renamed.hasAttribute("_COLOR_0")) {  // the target's own _COLOR_0 stays; COLOR_0 goes
      rep.warnings.push_back("result.glb: COLOR_0 left out (glTF would multiply the baked base colour by it); the "
                             "target's _COLOR_0 is kept as it was");
    } else {
      renamed.attributes["_COLOR_0"] = renamed.attributes.at("COLOR_0");
    }
    renamed.attributes.erase("COLOR_0");
    written = &renamed;
  }
  std::string flat_reason;
  Result<std::string> glb = writeGlbWithScene(*written, target, wo, &flat_reason);
  if (!glb) return glb.status();
  if (!target.scene.empty() && !flat_reason.empty()) {
    rep.warnings.push_back("result.glb: node hierarchy not kept (" + flat_reason + ")");
  }
  return glb;
}

// preview.png (docs/FORMAT.md §7.4): the source (the high-resolution mesh with the values the shot
// interpolates, or the target with its own attribute) above the result (the stored PNG, as the
// eval stage decoded it, reconstructed bilinearly at each point's UV, a tangent-space normal turned back into object space
// through result.glb's frame), drawn by preview/preview.h.
Result<std::string> previewStage(Inputs const& inputs, Mesh const& atlas_mesh, std::vector<Image const*> const& textures,
                                 std::vector<int> const& face_texture, SignalSpec const& spec,
                                 SignalEncoding const& encoding, BakeOptions const& o, ProgressCallback const& progress) {
  ProgressTicker tick(progress, "preview");
  if (!tick(0, "drawing")) return cancelled("cancelled");
  LoadedMesh const& carrier = inputs.high ? *inputs.high : inputs.target;
  Mesh const& source_mesh = carrier.mesh;
  Result<std::unique_ptr<Signal>> truth = internalError("no signal");
  if (spec.fromMaterial()) {
    truth = makeSurfaceSignal(inputs.material_values, defaultEncoding(spec, 3));
  } else {
    truth = makeVertexAttributeSignal(source_mesh, spec);
  }
  if (!truth) return Status(truth.status().code(), "preview: " + truth.status().message());
  Signal const& source = **truth;
  int const channels = source.channels();
  PreviewShading const shading = spec.kind == SignalKind::kNormal                        ? PreviewShading::kNormal
                                 : spec.kind == SignalKind::kColor || spec.kind == SignalKind::kBaseColor ||
                                           spec.kind == SignalKind::kEmissive
                                     ? PreviewShading::kColor
                                     : PreviewShading::kValue;
  bool const tangent = tangentSpace(o, encoding);
  std::optional<FrameSource> const frames = tangent ? std::optional<FrameSource>(FrameSource(atlas_mesh)) : std::nullopt;
  PreviewSurface top{&source_mesh, [&](int f, Eigen::Vector3d const& b, double* out) {
                       source.evaluate({f, b}, out);
                       if (shading == PreviewShading::kValue)
                         for (int k = 0; k < channels; ++k) out[k] = encodeChannel(out[k], encoding, k);
                     }, channels};
  PreviewSurface bottom{&atlas_mesh, [&](int f, Eigen::Vector3d const& b, double* out) {
                          Eigen::Vector2d uv = Eigen::Vector2d::Zero();
                          for (int k = 0; k < 3; ++k) uv += b[k] * atlas_mesh.UV.row(atlas_mesh.F(f, k)).transpose();
                          double c[4] = {0, 0, 0, 0};
                          bilinear(*textures[size_t(face_texture[size_t(f)])], uv.x(), uv.y(), c);
                          if (shading == PreviewShading::kValue) {
                            std::copy(c, c + channels, out);
                            return;
                          }
                          for (int k = 0; k < channels; ++k) out[k] = decodeChannel(c[k], encoding, k);
                          if (tangent) {
                            Eigen::Vector3d const n =
                                tangentToObject(renderedFrame(*frames, f, b), Eigen::Vector3d(out[0], out[1], out[2]));
                            for (int k = 0; k < 3; ++k) out[k] = n[k];
                          }
                        }, channels};
  PreviewOptions po;
  po.threads = o.threads;
  po.tick = [&](double f) { return tick(0.9 * f, "drawing"); };
  Result<Image> image = renderPreview(top, bottom, shading, po);
  if (!image) return image.status();
  return encodePng(*image, 8, [&](double f) { return tick(0.9 + 0.1 * f, "encoding"); }, o.threads);
}

// The atlas's figures: validity (a failed check is INTERNAL: the pipeline must never produce it),
// energies of every metric, per-chart details.
Status describeAtlas(Parameterized const& p, ParameterizedCharts const& param, BakedAtlas const& baked,
                     BakeOptions const& o, ProgressCallback const& progress, BakeReport& rep) {
  AtlasCheckOptions co;
  co.threads = o.threads;
  Mesh const& atlas_mesh = baked.atlas.atlas.mesh;
  int const size = baked.atlas.size;
  ProgressTicker tick(progress, "eval");
  // The measurement has brought eval to 1; the check reports there, so the stage's fraction never
  // goes back.
  Result<AtlasCheck> checked = checkAtlasWithProgress(atlas_mesh, size, size, co, [&](double) {
    return tick(1, "checking the atlas");
  });
  if (!checked) return checked.status();
  AtlasCheck const& check = *checked;
  if (o.uv != "optimize") {
    // The artist's layout: stacked islands (shared texels) and mirrored or folded ones are theirs
    // to make; reported, not refused.
    if (check.overlapping_texels > 0) {
      std::string const value = leastSquaresTexels(o, size)
                                    ? "each holds the least-squares value of every surface point that maps to it"
                                    : "each holds the sample of the lowest-numbered face on it (--texels point; "
                                      "--texels lsq gives one value for all of them)";
      rep.warnings.push_back("result: " + std::to_string(check.overlapping_texels) + " texels are shared by " +
                             (o.uv == "keep" ? "stacked or overlapping UV islands" : "folds of a UV island") +
                             "; " + value);
    }
    if (check.flipped_triangles > 0) {
      rep.warnings.push_back("result: " + std::to_string(check.flipped_triangles) +
                             " faces have the minority UV orientation of their island or no UV area (" +
                             std::to_string(check.degenerate_triangles) + " degenerate)");
    }
  } else if (!check.valid()) {
    return internalError("atlas check failed: " + std::to_string(check.flipped_triangles) +
                         " flipped triangles, " + std::to_string(check.overlapping_texels) +
                         " overlapping texels, " + std::to_string(check.out_of_range_uvs) +
                         " UVs out of range");
  }
  rep.charts = static_cast<int>(param.charts.size());
  rep.uv = o.uv;
  rep.size = size;
  rep.faces = p.mesh.numFaces();
  rep.vertices = atlas_mesh.numVertices();
  for (Metric m : {Metric::kLinear, Metric::kConstant, Metric::kStretch}) {
    rep.energies[metricName(m)] = chartEnergy(m, p.tensors, atlas_mesh, p.all_faces).energy;
  }
  rep.energy = rep.energies[metricName(p.metric)];
  setPrediction(rep.sae, baked.atlas.predicted, leastSquaresTexels(o, baked.atlas.size), p.quantization);
  rep.sae.measured = baked.sae.rms;
  rep.sae.max = baked.sae.max;
  rep.sae.samples = baked.sae.samples;
  rep.utilization = check.utilization;
  rep.coverage = check.coverage;
  rep.stretch = check.stretch;
  rep.flipped_triangles = check.flipped_triangles;
  rep.overlapping_texels = check.overlapping_texels;
  rep.stretch_fraction = param.stretch_fraction;
  for (size_t c = 0; c < param.charts.size(); ++c) {
    ParameterizedChart const& pc = param.charts[c];
    rep.chart_details.push_back({static_cast<int>(pc.faces.size()), pc.energy, pc.weight,
                                    pc.iterations, baked.atlas.atlas.rotation[c] * 90});
  }
  return Status::ok();
}


// ------------------------------------------------------------------------------------ atlases
// What the stages from charts to eval made of one atlas: the whole target, or one material's faces
// (BakeOptions::atlas_per "material").
struct AtlasOutcome {
  Mesh mesh;                        // the atlas mesh: the faces given, in order, with their UVs
  std::vector<std::string> pngs;    // per map, its stored texture
  Image stored;                     // the first map's texture decoded (with a preview)
  int size = 0;
};

// A signal of the target read on some of its faces: face i of the part is faces[i] of the target,
// with the same corners (mesh.h subMesh), so barycentric points carry over.
class FaceSubsetSignal final : public Signal {
 public:
  FaceSubsetSignal(Signal const& whole, std::vector<int> const& faces) : whole_(whole), faces_(faces) {}
  int channels() const override { return whole_.channels(); }
  void evaluate(SurfacePoint const& p, double* out) const override {
    whole_.evaluate({faces_[size_t(p.face)], p.bary}, out);
  }
  void evaluateMany(std::vector<SurfacePoint> const& points, Eigen::MatrixXd& out) const override {
    std::vector<SurfacePoint> mapped(points);
    for (SurfacePoint& p : mapped) p.face = faces_[size_t(p.face)];
    whole_.evaluateMany(mapped, out);
  }
  SignalEncoding encoding() const override { return whole_.encoding(); }

 private:
  Signal const& whole_;
  std::vector<int> const& faces_;
};

// The charts, tensors, parameterization, packing, [tuning,] bake and measurement of one atlas of
// `mesh`, whose maps are `signals` (one per entry of `maps`, read on this mesh). Fills `rep` with
// the atlas's figures.
// `label` is the first charts event's message; `whole_faces` and `atlases` are what the memory
// checks count (Parameterized).
Result<AtlasOutcome> atlasStages(Mesh const& mesh, std::vector<Signal const*> const& signals,
                                 std::vector<MapState> const& maps, int64_t source_faces, BakeOptions const& o,
                                 ProgressCallback const& progress, StageTimer& timer, BakeReport& rep,
                                 std::string const& label = "", int64_t whole_faces = -1, int atlases = 1) {
  Metric const metric = *parseMetric(o.metric);
  bool const several = maps.size() > 1;
  Signal const& signal = *signals[0];
  ConcatenatedSignal const all_maps(signals);
  if (!report(progress, {"charts", 0, 0, 0, label})) return cancelled("cancelled");
  Signal const& chart_signal = several ? static_cast<Signal const&>(all_maps) : signal;
  // Each map's tensors; with several, their sum weighted by the mean energy over each map's own.
  std::vector<FaceTensors> map_tensors;
  auto tensorsOfMaps = [&](ProgressCallback const& cb) -> Status {
    for (size_t i = 0; i < maps.size(); ++i) {
      ProgressCallback part;
      if (cb) {
        part = [&cb, i, n = maps.size()](Progress const& q) {
          Progress r = q;
          r.stage = "tensors";
          r.fraction = (double(i) + std::clamp(q.fraction, 0.0, 1.0)) / double(n);
          return cb(r);
        };
      }
      Result<FaceTensors> tensors = tensorStage(mesh, *signals[i], maps[i].shot, o, part);
      if (!tensors) return tensors.status();
      map_tensors.push_back(std::move(tensors).value());
    }
    return Status::ok();
  };
  Result<ChartSet> charts = invalidArgument("charts: not run");
  if (availableThreads(o.threads) < 2) {
    charts = chartStage(mesh, chart_signal, o, progress);
    if (!charts) return charts.status();
    timer.lap("charts");
    if (Status s = tensorsOfMaps(progress); !s) return s;
  } else {
    // The charts and the tensors read the same mesh and signals and not each other's results, and
    // the segmentation runs on one thread (VSA's floods are sequential): on a thread of its own it
    // runs beside the tensors' parallel fits, which take the job's other threads (and all of them
    // once the charts are done: runBeside). The results are those
    // of one after the other. Progress goes out one event at a time: the charts' events, the
    // tensors' as heartbeats of the charts (their last event again) until the charts are done,
    // then the tensors' own. A cancel or a failure of either stops both.
    std::mutex mu;
    bool stop = false, charts_done = false;
    Progress last_charts{"charts", 0, 0, 0, label};
    auto send = [&](Progress const& p) {  // under mu
      if (stop) return false;
      if (!report(progress, p)) stop = true;
      return !stop;
    };
    ProgressCallback charts_cb = [&](Progress const& p) {
      std::lock_guard lock(mu);
      last_charts = p;
      return send(p);
    };
    ProgressCallback tensors_cb = [&](Progress const& p) {
      std::lock_guard lock(mu);
      return send(charts_done ? p : last_charts);
    };
    auto const t0 = std::chrono::steady_clock::now();
    auto since = [&t0] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
    double charts_seconds = 0;
    Status tensors_status;
    double tensors_seconds = 0;
    runBeside(
        [&] {
          Result<ChartSet> c = internalError("charts: not run");
          try {
            c = chartStage(mesh, chart_signal, o, charts_cb);
          } catch (std::exception const& e) {  // not to end the process from this thread
            c = internalError(std::string("charts: ") + e.what());
          }
          std::lock_guard lock(mu);
          charts = std::move(c);
          charts_seconds = since();
          charts_done = true;
          if (!charts) stop = true;  // the tensors then stop at their next event
        },
        [&] {
          tensors_status = tensorsOfMaps(tensors_cb);
          tensors_seconds = since();
          if (!tensors_status) {
            std::lock_guard lock(mu);
            stop = true;  // the charts then stop at their next event
          }
        });
    timer.concurrent({{"charts", charts_seconds}, {"tensors", tensors_seconds}});
    if (!charts) return charts.status();
    if (!tensors_status) return tensors_status;
    if (!report(progress, {"tensors", 1, 0, 0, ""})) return cancelled("cancelled");
  }
  std::vector<double> energy(maps.size(), 0.0), weight(maps.size(), 1.0);
  if (several) {
    double mean = 0;
    for (size_t i = 0; i < maps.size(); ++i) mean += (energy[i] = isometricEnergy(map_tensors[i], metric)) / maps.size();
    for (size_t i = 0; i < maps.size(); ++i) weight[i] = energy[i] > 0 && metric != Metric::kStretch ? mean / energy[i] : 0.0;
    if (metric == Metric::kStretch) std::fill(weight.begin(), weight.end(), 1.0);
  }
  FaceTensors const combined = several ? combinedTensors(map_tensors, weight) : FaceTensors{};
  FaceTensors const& tensors = several ? combined : map_tensors[0];
  timer.lap("tensors");

  std::vector<int> all_faces(mesh.numFaces());
  std::iota(all_faces.begin(), all_faces.end(), 0);
  Parameterized const p{mesh,          *charts,   tensors,
                        metric,        std::move(all_faces), o.threads,
                        maps[0].values.get(), whole_faces >= 0 ? whole_faces : mesh.numFaces(), atlases,
                        quantizationVariance(maps[0].encoding, o.bits)};
  Result<ParameterizedCharts> param = o.uv == "optimize"
                                          ? paramStage(p, o.stretch_fraction, stageProgress(progress, "param"))
                                          : laidOutStage(p, o.uv, progress);
  if (!param) return param.status();
  timer.lap("param");

  Result<SizedAtlas> sized = packStage(p, *param, source_faces, o, progress, rep);
  bool const budget = o.chart_count == "budget";
  // With a chart budget, fewer charts may fit where the default's did not.
  if (!sized && !(budget && sized.status().code() == StatusCode::kResourceExhausted)) {
    if (sized.status().code() == StatusCode::kResourceExhausted && o.charts == "auto" && o.uv == "optimize" &&
        o.target_sae <= 0)
      return Status(sized.status().code(), sized.status().message() + "; --chart-count budget tries fewer charts");
    return sized.status();
  }
  timer.lap("pack");
  if (budget) {
    Result<std::optional<ChartCandidate>> fewer =
        budgetStage(mesh, several ? static_cast<Signal const&>(all_maps) : signal, p, sized ? &*sized : nullptr,
                    sized ? "" : sized.status().toString(), fixedSize(o), o, progress, rep);
    if (!fewer) return fewer.status();
    if (*fewer) {  // p.charts is *charts: the later stages see the winner's
      *charts = std::move((*fewer)->charts);
      *param = std::move((*fewer)->param);
      sized = std::move((*fewer)->sized);
    }
    if (!sized) {  // no chart count could be packed at this size
      if (sized.status().code() != StatusCode::kResourceExhausted) return sized.status();
      int fewest = p.charts.count;
      for (BakeReport::ChartBudgetTry const& t : rep.chart_budget)
        if (t.charts > 0) fewest = std::min(fewest, t.charts);  // 0: a segmentation that failed
      int const n = fixedSize(o);
      return resourceExhausted("pack: no chart count tried fits into " + std::to_string(n) + "x" + std::to_string(n) +
                               " texels with gutter " + std::to_string(o.gutter) + " (the fewest was " +
                               std::to_string(fewest) + " charts; each connected part is at least one); a larger "
                               "size or a smaller gutter would fit");
    }
    timer.lap("budget");
  }

  std::string png;  // with tuning: the winning try's texture, which bakeStage reuses
  if (o.tune_stretch_fraction) {
    Result<std::string> tuned =
        tuneStage(p, *param, *sized, signal, map_tensors[0].samples.get(), maps[0].encoding, o, progress, rep);
    if (!tuned) return tuned.status();
    png = std::move(tuned).value();
    timer.lap("tune");
  }

  Result<BakedAtlas> baked = bakeStage(p, *param, std::move(sized).value(), std::move(png), signal,
                                       map_tensors[0].samples.get(), maps[0].encoding, source_faces, o, progress,
                                       timer, rep);
  if (!baked) return baked.status();
  Mesh const& atlas_mesh = baked->atlas.atlas.mesh;
  AtlasOutcome out;
  out.pngs.push_back(baked->png);
  // The other maps in the same atlas: each baked and measured as the first was.
  std::vector<SaeResult> measured{baked->sae};
  for (size_t i = 1; i < maps.size(); ++i) {
    MapState const& m = maps[i];
    Result<std::string> encoded =
        bakePng(baked->atlas, *signals[i], m.encoding, o, stageProgress(progress, "bake"),
                supersampleFactor(o, m.values.get(), baked->atlas.texels_per_area, baked->atlas.size),
                map_tensors[i].samples.get());
    if (!encoded) return encoded.status();
    out.pngs.push_back(std::move(encoded).value());
    timer.lap("bake");
    Result<SaeResult> sae =
        measureStored(out.pngs.back(), atlas_mesh, m.encoding, *signals[i], evalOptions(o, m.encoding), progress, "eval");
    if (!sae) return sae.status();
    measured.push_back(*sae);
    timer.lap("eval");
  }
  if (Status s = describeAtlas(p, *param, *baked, o, progress, rep); !s) return s;
  timer.lap("eval");
  rep.supersample = supersampleFactor(o, maps[0].values.get(), baked->atlas.texels_per_area, baked->atlas.size);
  rep.texels = leastSquaresTexels(o, baked->atlas.size) ? "lsq" : "point";
  rep.gutter_rule = bilinearGutters(o, baked->atlas.size) ? "bilinear" : "footprint";
  if (several) {
    // Each map's prediction on the same atlas: its adjacencies once.
    FaceAdjacency const seams = faceAdjacency(atlas_mesh, {}, /*uv_seams=*/true), welded = faceAdjacency(atlas_mesh);
    for (size_t i = 0; i < maps.size(); ++i) {
      SaePrediction const predicted = predictedSae(map_tensors[i], atlas_mesh, p.all_faces, baked->atlas.size,
                                                   baked->atlas.size, &seams, &welded);
      BakeReport::Map entry;
      entry.signal = maps[i].spec.kindString();
      entry.texture = maps[i].texture;
      entry.slot = materialSlotName(maps[i].slot);
      entry.energy = energy[i];
      entry.weight = weight[i];
      entry.supersample = supersampleFactor(o, maps[i].values.get(), baked->atlas.texels_per_area, baked->atlas.size);
      setPrediction(entry.sae, predicted, leastSquaresTexels(o, baked->atlas.size), quantizationVariance(maps[i].encoding, o.bits));
      entry.sae.measured = measured[i].rms;
      entry.sae.max = measured[i].max;
      entry.sae.samples = measured[i].samples;
      rep.maps.push_back(entry);
    }
    // The top-level figures are the first map's (describeAtlas predicted from the sum).
    BakeReport::Sae const& first = rep.maps[0].sae;
    rep.sae.predicted = first.predicted;
    rep.sae.predicted_taylor = first.predicted_taylor;
    rep.sae.predicted_with_kinks = first.predicted_with_kinks;
    rep.sae.terms = first.terms;
  }
  rep.area = 0;
  for (double a : tensors.area) rep.area += a;
  out.size = baked->atlas.size;
  out.stored = std::move(baked->stored);
  out.mesh = std::move(baked->atlas.atlas.mesh);
  return out;
}

// BakeOptions::atlas_per "material": the target's faces grouped by their primitive's material, in
// increasing material index, the faces without a material last. Empty for "scene", and for a target
// whose faces carry no primitive (OFF, OBJ, PLY).
std::vector<MaterialAtlas> materialAtlases(LoadedMesh const& target, BakeOptions const& o) {
  if (o.atlas_per != "material") return {};
  Mesh const& mesh = target.mesh;
  if (mesh.face_primitive.size() != size_t(mesh.numFaces()) || target.primitives.empty()) return {};
  // A material index the file's materials do not have is no material, as the writer takes it.
  nlohmann::json const materials = target.materials.materials_json.empty()
                                       ? nlohmann::json::array()
                                       : nlohmann::json::parse(target.materials.materials_json, nullptr, false);
  int const known = materials.is_array() ? static_cast<int>(materials.size()) : 0;
  std::map<int, std::vector<int>> by_material;
  for (int f = 0; f < mesh.numFaces(); ++f) {
    int const p = mesh.face_primitive[size_t(f)];
    int material = p >= 0 && size_t(p) < target.primitives.size() ? target.primitives[size_t(p)].material : -1;
    if (material >= known) material = -1;
    by_material[material < 0 ? std::numeric_limits<int>::max() : material].push_back(f);
  }
  std::vector<MaterialAtlas> out;
  for (auto& [key, faces] : by_material) {
    MaterialAtlas a;
    a.material = key == std::numeric_limits<int>::max() ? -1 : key;
    a.faces = std::move(faces);
    out.push_back(std::move(a));
  }
  return out;
}

// report.json of a bake with one atlas per material: `atlases` (each atlas's own figures) and the
// top-level figures of the whole result: counts and energies summed, the SAE measured on the whole
// result (every atlas at once) and predicted as the area-weighted RMS of the atlases' predictions,
// utilization, coverage and stretch as the atlases' means weighted by their texels (coverage,
// utilization) or areas (stretch).
void describeAtlases(std::vector<MaterialAtlas> const& atlases, std::vector<BakeReport> const& parts,
                     std::vector<SaeResult> const& measured, std::vector<MapState> const& maps,
                     Mesh const& atlas_mesh, BakeReport& rep) {
  double area = 0, texels = 0;
  for (BakeReport const& r : parts) {
    area += r.area;
    texels += double(r.size) * r.size;
  }
  auto by_area = [&](auto value) {
    double sum = 0;
    for (BakeReport const& r : parts) sum += area > 0 ? r.area / area * value(r) : 0;
    return sum;
  };
  auto by_texels = [&](auto value) {
    double sum = 0;
    for (BakeReport const& r : parts) sum += texels > 0 ? double(r.size) * r.size / texels * value(r) : 0;
    return sum;
  };
  BakeReport const& first = parts[0];
  rep.uv = first.uv;
  rep.stretch_fraction = first.stretch_fraction;
  rep.supersample = first.supersample;
  rep.texels = first.texels;
  rep.gutter_rule = first.gutter_rule;
  rep.charts = 0;
  rep.size = 0;
  rep.flipped_triangles = rep.overlapping_texels = 0;
  for (size_t g = 0; g < parts.size(); ++g) {
    BakeReport const& r = parts[g];
    rep.charts += r.charts;
    rep.size = std::max(rep.size, r.size);
    rep.flipped_triangles += r.flipped_triangles;
    rep.overlapping_texels += r.overlapping_texels;
    for (auto const& [metric, e] : r.energies) rep.energies[metric] += e;
    rep.chart_details.insert(rep.chart_details.end(), r.chart_details.begin(), r.chart_details.end());
    if (r.sae.target) rep.sae.baked_sizes.insert(rep.sae.baked_sizes.end(), r.sae.baked_sizes.begin(), r.sae.baked_sizes.end());
    BakeReport::Atlas a;
    a.material = atlases[g].material;
    a.faces = static_cast<int>(atlases[g].faces.size());
    a.textures = atlases[g].textures;
    a.charts = r.charts;
    a.size = r.size;
    a.sae = r.sae;
    a.utilization = r.utilization;
    a.coverage = r.coverage;
    a.stretch = r.stretch;
    a.stretch_fraction = r.stretch_fraction;
    a.tuned = r.tuned;
    a.tune_samples = r.tune_samples;
    a.tune_tries = r.tune_tries;
    a.chart_budget = r.chart_budget;
    a.maps = r.maps;
    for (size_t i = 0; i < a.maps.size(); ++i) a.maps[i].texture = atlases[g].textures[i];
    rep.atlases.push_back(std::move(a));
  }
  rep.energy = rep.energies[rep.metric];
  rep.faces = atlas_mesh.numFaces();
  rep.vertices = atlas_mesh.numVertices();
  rep.utilization = by_texels([](BakeReport const& r) { return r.utilization; });
  rep.coverage = by_texels([](BakeReport const& r) { return r.coverage; });
  rep.stretch = by_area([](BakeReport const& r) { return r.stretch; });
  // Each prediction the area-weighted RMS of the atlases', the terms summed.
  auto predicted = [&](size_t map, BakeReport::Sae& out) {
    auto rms = [&](double BakeReport::Sae::*field) {
      return std::sqrt(by_area([&](BakeReport const& r) {
        double const v = (r.maps.empty() ? r.sae : r.maps[map].sae).*field;
        return v * v;
      }));
    };
    out.predicted = rms(&BakeReport::Sae::predicted);
    out.predicted_taylor = rms(&BakeReport::Sae::predicted_taylor);
    out.predicted_with_kinks = rms(&BakeReport::Sae::predicted_with_kinks);
    out.terms.clear();
    for (BakeReport const& r : parts) {
      for (auto const& [term, v] : (r.maps.empty() ? r.sae : r.maps[map].sae).terms) out.terms[term] += v;
    }
  };
  predicted(0, rep.sae);
  rep.sae.measured = measured[0].rms;
  rep.sae.max = measured[0].max;
  rep.sae.samples = measured[0].samples;
  if (maps.size() > 1) {
    for (size_t i = 0; i < maps.size(); ++i) {
      BakeReport::Map entry = first.maps[i];
      entry.texture = "";  // one per atlas: `atlases`
      entry.energy = 0;
      for (BakeReport const& r : parts) entry.energy += r.maps[i].energy;
      entry.weight = by_area([&](BakeReport const& r) { return r.maps[i].weight; });
      predicted(i, entry.sae);
      entry.sae.measured = measured[i].rms;
      entry.sae.max = measured[i].max;
      entry.sae.samples = measured[i].samples;
      rep.maps.push_back(entry);
    }
  }
}

}  // namespace

namespace {
nlohmann::json saeJson(BakeReport::Sae const& sae) {
  return {{"predicted", sae.predicted},
          {"predicted_taylor", sae.predicted_taylor},
          {"predicted_with_kinks", sae.predicted_with_kinks},
          {"terms", sae.terms},
          {"measured", sae.measured},
          {"max", sae.max},
          {"samples", sae.samples}};
}
}  // namespace

std::string reportJson(BakeReport const& r) {
  nlohmann::json rj;
  rj["charts"] = r.charts;
  rj["uv"] = r.uv;
  rj["size"] = {r.size, r.size};
  rj["metric"] = r.metric;
  rj["signal"] = r.signal;
  rj["bits"] = r.bits;
  rj["gutter"] = r.gutter;
  rj["gutter_rule"] = r.gutter_rule;
  rj["texels"] = r.texels;
  rj["faces"] = r.faces;
  rj["source_faces"] = r.source_faces;
  rj["memory_estimate_mb"] = std::round(static_cast<double>(r.memory_estimate_bytes) / (1 << 20));
  rj["vertices"] = r.vertices;
  rj["energy"] = r.energy;
  rj["energies"] = r.energies;
  rj["sae"] = saeJson(r.sae);
  if (r.sae.target) {
    rj["sae"]["target"] = *r.sae.target;
    rj["sae"]["baked_sizes"] = r.sae.baked_sizes;
  }
  rj["utilization"] = r.utilization;
  rj["coverage"] = r.coverage;
  rj["stretch"] = r.stretch;
  rj["flipped_triangles"] = r.flipped_triangles;
  rj["overlapping_texels"] = r.overlapping_texels;
  rj["stretch_fraction"] = r.stretch_fraction;
  rj["supersample"] = r.supersample;
  auto tuningJson = [](int64_t samples, std::vector<BakeReport::TuneTry> const& list) {
    nlohmann::json tries = nlohmann::json::array();
    for (BakeReport::TuneTry const& t : list) {
      if (t.sae) {
        tries.push_back({{"stretch_fraction", t.stretch_fraction}, {"sae", *t.sae}});
      } else {
        tries.push_back({{"stretch_fraction", t.stretch_fraction}, {"sae", nullptr}, {"error", t.error}});
      }
    }
    return nlohmann::json{{"samples", samples}, {"tries", tries}};
  };
  if (r.tuned) rj["stretch_fraction_tuning"] = tuningJson(r.tune_samples, r.tune_tries);
  auto budgetJson = [](std::vector<BakeReport::ChartBudgetTry> const& list) {
    nlohmann::json tries = nlohmann::json::array();
    for (BakeReport::ChartBudgetTry const& t : list) {
      nlohmann::json j = {{"max_charts", t.max_charts},
                          {"charts", t.charts},
                          {"predicted", std::isfinite(t.predicted) ? nlohmann::json(t.predicted) : nlohmann::json()},
                          {"chosen", t.chosen}};
      if (!t.error.empty()) j["error"] = t.error;
      tries.push_back(std::move(j));
    }
    return tries;
  };
  if (!r.chart_budget.empty()) rj["chart_budget"] = budgetJson(r.chart_budget);
  nlohmann::json per_chart = nlohmann::json::array();
  for (BakeReport::Chart const& c : r.chart_details) {
    per_chart.push_back({{"faces", c.faces},
                         {"energy", c.energy},
                         {"weight", c.weight},
                         {"iterations", c.iterations},
                         {"rotation", c.rotation_degrees}});
  }
  rj["chart_details"] = per_chart;
  if (r.pairing) {
    nlohmann::json q;
    for (size_t i = 0; i < r.pairing->distance_quantiles.size() && i < std::size(kShotQuantiles); ++i) {
      char key[16];
      std::snprintf(key, sizeof key, kShotQuantiles[i] < 1 ? "p%g" : "max", 100 * kShotQuantiles[i]);
      q[key] = r.pairing->distance_quantiles[i];
    }
    rj["pairing"] = {{"max_distance_option", r.pairing->option},
                     {"max_distance", r.pairing->max_distance},
                     {"points", r.pairing->points},
                     {"missed_share", r.pairing->missed_share},
                     {"distance", q}};
  }
  auto mapsJson = [](std::vector<BakeReport::Map> const& list) {
    nlohmann::json maps = nlohmann::json::array();
    for (BakeReport::Map const& m : list) {
      nlohmann::json j = {{"signal", m.signal},
                          {"slot", m.slot},
                          {"energy", m.energy},
                          {"weight", m.weight},
                          {"supersample", m.supersample},
                          {"sae", saeJson(m.sae)}};
      if (!m.texture.empty()) j["texture"] = m.texture;
      maps.push_back(std::move(j));
    }
    return maps;
  };
  if (!r.maps.empty()) rj["maps"] = mapsJson(r.maps);
  if (!r.atlases.empty()) {
    nlohmann::json atlases = nlohmann::json::array();
    for (BakeReport::Atlas const& a : r.atlases) {
      nlohmann::json j = {{"material", a.material >= 0 ? nlohmann::json(a.material) : nlohmann::json()},
                          {"faces", a.faces},
                          {"textures", a.textures},
                          {"charts", a.charts},
                          {"size", {a.size, a.size}},
                          {"sae", saeJson(a.sae)},
                          {"utilization", a.utilization},
                          {"coverage", a.coverage},
                          {"stretch", a.stretch},
                          {"stretch_fraction", a.stretch_fraction}};
      if (a.tuned) j["stretch_fraction_tuning"] = tuningJson(a.tune_samples, a.tune_tries);
      if (!a.chart_budget.empty()) j["chart_budget"] = budgetJson(a.chart_budget);
      if (a.sae.target) j["sae"]["baked_sizes"] = a.sae.baked_sizes;
      if (!a.maps.empty()) j["maps"] = mapsJson(a.maps);
      atlases.push_back(std::move(j));
    }
    rj["atlas_per"] = "material";
    rj["atlases"] = atlases;
  }
  rj["warnings"] = r.warnings;
  rj["seconds"] = r.seconds;
  return rj.dump(2) + "\n";
}

Result<BakeOutputs> bake(BakeInputs const& in, BakeOptions const& o, ProgressCallback const& user_progress) {
  if (Status s = validateBakeOptions(o); !s) return s;
  ProgressMeter meter(user_progress, in, o);
  ProgressCallback const progress = meter.callback();
  Metric const metric = *parseMetric(o.metric);
  std::vector<MapState> maps;
  std::vector<SignalSpec> const specs = *mapSpecs(o);  // validated above
  for (SignalSpec const& spec : specs) {
    maps.emplace_back();
    maps.back().spec = spec;
  }
  bool const several = maps.size() > 1;
  SignalSpec const spec = maps[0].spec;
  bool const from_material =
      std::any_of(maps.begin(), maps.end(), [](MapState const& m) { return m.spec.fromMaterial(); });
  BakeReport rep;
  rep.metric = metricName(metric);
  rep.signal = spec.kindString();
  rep.bits = o.bits;
  rep.gutter = o.gutter;
  if (o.target_sae > 0) rep.sae.target = o.target_sae;
  StageTimer timer(rep.seconds);
  auto begin = [&](char const* stage) { return report(progress, {stage, 0, 0, 0, ""}); };

  if (!begin("load")) return cancelled("cancelled");
  Result<Inputs> inputs = loadStage(in, o, from_material, rep);
  if (!inputs) return inputs.status();
  Mesh const& mesh = inputs->target.mesh;
  int64_t const source_faces = inputs->high ? inputs->high->mesh.numFaces() : 0;
  meter.estimate(mesh.numFaces(), static_cast<double>(source_faces));
  // The smallest texture this bake can have (a --target-sae search starts at 64).
  if (Status s = checkBakeMemory(mesh.numFaces(), source_faces, o.size > 0 ? o.size : o.target_sae > 0 ? 64 : 512, o); !s)
    return s;
  if (o.uv != "optimize" && !mesh.hasUV())
    return invalidArgument("mesh: --uv " + o.uv + " needs the target's TEXCOORD_0, and " +
                           (in.mesh_name.empty() ? std::string("the mesh") : in.mesh_name) +
                           " has none (--uv optimize makes UVs)");
  if (o.uv == "keep") {
    if (Status s = checkKeptUvs(mesh); !s) return s;
  }
  timer.lap("load");

  if (!begin("signal")) return cancelled("cancelled");
  for (MapState& m : maps) {
    Result<std::unique_ptr<Signal>> signal = signalStage(*inputs, m.spec, o, &m.values);
    if (!signal) return signal.status();
    m.signal = std::move(signal).value();
    m.shot = inputs->high != nullptr;
    m.encoding = defaultEncoding(m.spec, m.signal->channels());
    Result<GltfWriteOptions::Material> const slot = materialSlot(o, m.spec, m.signal->channels());
    if (!slot) return slot.status();
    m.slot = *slot;
    // A colour map, and what fills a colour slot of glTF (base colour, emissive), is stored
    // sRGB-encoded, as glTF reads those textures (docs/FORMAT.md §4).
    m.encoding.srgb = m.spec.kind == SignalKind::kColor || m.spec.kind == SignalKind::kBaseColor ||
                      m.spec.kind == SignalKind::kEmissive || m.slot == GltfWriteOptions::Material::kBaseColor ||
                      m.slot == GltfWriteOptions::Material::kEmissive;
    m.texture = textureName(m.spec, several);
  }
  inputs->material_values = maps[0].values;  // what the preview draws
  Signal const& signal = *maps[0].signal;
  if (inputs->high) {
    if (Status st = pairingStage(mesh, signal, o, progress, rep); !st) return st;
  }
  timer.lap("signal");

  // The atlases: one for the whole target, or one per material (BakeOptions::atlas_per).
  std::vector<MaterialAtlas> atlases = materialAtlases(inputs->target, o);
  if (o.atlas_per == "material" && atlases.size() < 2) {
    rep.warnings.push_back("atlas per material: the target has " +
                           std::string(atlases.empty()              ? "no glTF primitives"
                                       : atlases[0].material < 0 ? "no material"
                                                                  : "one material") +
                           ", so it has one atlas");
    atlases.clear();
  }
  if (!atlases.empty()) {
    if (Status s = checkBakeMemory(mesh.numFaces(), source_faces, o.size > 0 ? o.size : o.target_sae > 0 ? 64 : 512, o,
                                   static_cast<int>(atlases.size()));
        !s)
      return s;
    meter.estimate(mesh.numFaces(), static_cast<double>(source_faces), static_cast<int>(atlases.size()));
  }

  Mesh atlas_mesh;
  std::vector<Image> decoded;        // with several atlases: the first map's textures, decoded
  std::vector<int> face_texture(size_t(mesh.numFaces()), 0);
  Image stored;                      // with one atlas: its first map's texture, decoded
  int final_size = 0;
  if (atlases.empty()) {
    std::vector<Signal const*> signals;
    for (MapState const& m : maps) signals.push_back(m.signal.get());
    Result<AtlasOutcome> a = atlasStages(mesh, signals, maps, source_faces, o, progress, timer, rep);
    if (!a) return a.status();
    atlas_mesh = std::move(a->mesh);
    for (size_t i = 0; i < maps.size(); ++i) maps[i].png = std::move(a->pngs[i]);
    stored = std::move(a->stored);
    final_size = a->size;
  } else {
    // Each material's faces as a mesh of their own, its signals read through the face map.
    std::vector<Mesh> parts;
    std::vector<std::vector<int>> part_faces;
    std::vector<BakeReport> part_reports;
    double const total_faces = mesh.numFaces();
    double done_faces = 0;
    for (size_t g = 0; g < atlases.size(); ++g) {
      MaterialAtlas& a = atlases[g];
      meter.part(done_faces / total_faces * 0.95, (done_faces + double(a.faces.size())) / total_faces * 0.95);
      done_faces += double(a.faces.size());
      Mesh const part = subMesh(mesh, a.faces);
      std::vector<std::unique_ptr<Signal>> own;
      std::vector<Signal const*> signals;
      for (MapState const& m : maps) {
        own.push_back(std::make_unique<FaceSubsetSignal>(*m.signal, a.faces));
        signals.push_back(own.back().get());
      }
      std::string const label = a.material >= 0 ? "material " + std::to_string(a.material) : "no material";
      BakeReport part_rep;
      part_rep.metric = rep.metric;
      part_rep.sae.target = rep.sae.target;
      Result<AtlasOutcome> outcome =
          atlasStages(part, signals, maps, source_faces, o, progress, timer, part_rep,
                      label + " (" + std::to_string(a.faces.size()) + " faces)", mesh.numFaces(),
                      static_cast<int>(atlases.size()));
      if (!outcome) return Status(outcome.status().code(), label + ": " + outcome.status().message());
      for (size_t i = 0; i < maps.size(); ++i) {
        std::string const name = maps[i].texture;  // texture.png or texture-KIND.png
        a.textures.push_back(name.substr(0, name.size() - 4) + "-material" +
                             (a.material >= 0 ? std::to_string(a.material) : std::string("none")) + ".png");
        a.pngs.push_back(std::move(outcome->pngs[i]));
      }
      for (std::string const& w : part_rep.warnings) rep.warnings.push_back(label + ": " + w);
      for (int f : a.faces) face_texture[size_t(f)] = static_cast<int>(g);
      final_size = std::max(final_size, outcome->size);
      parts.push_back(std::move(outcome->mesh));
      part_faces.push_back(a.faces);
      part_reports.push_back(std::move(part_rep));
    }
    meter.part(0.95, 1);
    Result<Mesh> merged = mergeMeshes(parts, part_faces, mesh.numFaces());
    if (!merged) return internalError("atlas per material: " + merged.status().message());
    atlas_mesh = std::move(merged).value();
    // The result as a renderer shows it: every atlas measured at once, on one stream of points.
    std::vector<SaeResult> measured;
    for (size_t i = 0; i < maps.size(); ++i) {
      std::vector<std::string> pngs;
      for (MaterialAtlas const& a : atlases) pngs.push_back(a.pngs[i]);
      std::vector<Image> images;
      Result<SaeResult> sae = measureStoredAtlases(pngs, face_texture, atlas_mesh, maps[i].encoding, *maps[i].signal,
                                                   evalOptions(o, maps[i].encoding), progress, "eval",
                                                   i == 0 && o.preview ? &decoded : nullptr);
      if (!sae) return sae.status();
      measured.push_back(*sae);
      timer.lap("eval");
    }
    describeAtlases(atlases, part_reports, measured, maps, atlas_mesh, rep);
  }
  rep.source_faces = source_faces;
  rep.memory_estimate_bytes =
      estimateBakeBytes(mesh.numFaces(), source_faces, final_size, o.tune_stretch_fraction, leastSquaresTexels(o, final_size),
                        static_cast<int>(maps.size()), std::max<int>(1, static_cast<int>(atlases.size())));
  std::string preview;
  if (o.preview) {
    if (!begin("preview")) return cancelled("cancelled");
    std::vector<Image const*> textures;
    if (atlases.empty()) {
      textures.push_back(&stored);
    } else {
      for (Image const& image : decoded) textures.push_back(&image);
    }
    Result<std::string> drawn =
        previewStage(*inputs, atlas_mesh, textures, face_texture, spec, maps[0].encoding, o, progress);
    if (!drawn) return drawn.status();
    preview = std::move(drawn).value();
    timer.lap("preview");
  }

  Result<std::string> glb = writeStage(atlas_mesh, inputs->target, maps, atlases, o, rep);
  if (!glb) return glb.status();
  timer.lap("write");
  timer.total();
  if (!meter.finish()) return cancelled("cancelled");

  BakeOutputs out;
  out.add("result.glb", std::move(glb).value());
  if (atlases.empty()) {
    for (MapState& m : maps) out.add(m.texture, std::move(m.png));
  } else {
    for (MaterialAtlas& a : atlases)
      for (size_t i = 0; i < maps.size(); ++i) out.add(a.textures[i], std::move(a.pngs[i]));
  }
  if (o.preview) out.add("preview.png", std::move(preview));
  out.add("report.json", reportJson(rep));
  return out;
}

}  // namespace sigparam
