// The option, input and output types of a bake: what the core's bake() (pipeline/bake.h) and the
// client SDK's Client::bake take and return. Header-only (installed with the SDK).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace sigparam {

struct BakeOptions {
  std::string signal_kind = "normal";  // "normal", "color" or "attribute:NAME"
  std::string metric = "linear";       // "linear", "constant" or "stretch"
  std::string charts = "auto";         // "auto", "uv", "components" or "attribute:NAME"
  // How many automatic charts: "fixed" (default: the segmentation's own count) or "budget" (also
  // segment with fewer charts, parameterize and pack each at the texture size, and keep the count
  // whose predicted SAE, gutters included, is lowest: metric/energy.h modelledSae; docs/RESULTS.md
  // "A chart count that fits the budget"). budget needs charts "auto" and uv "optimize", and not target_sae.
  std::string chart_count = "fixed";
  int size = 0;               // texture width = height in texels; 0 = choose (target_sae or 512)
  double target_sae = 0;      // > 0: smallest power-of-two size predicted within 30 % of it, then
                              // one size up while the measured SAE misses it (up to max_size, and
                              // only while each doubling lowers it by at least 1.3x); the sizes
                              // tried are report.json's sae.baked_sizes
  int bits = 8;               // 8 or 16 bits per channel
  int gutter = 2;             // gutter width in texels
  // How the gutter is measured (atlas/pack.h): "bilinear" (with gutter >= 2: no texel read by
  // bilinear lookups in two charts, gutter − 2 texels between what they read; lion-head at 128²
  // utilization 0.44 → 0.53; docs/RESULTS.md "Bilinear gutters"), "footprint" (gutter texels
  // between the texels two charts' triangles meet, the rule before 2026-12-24) or "auto" (default:
  // bilinear up to kBilinearGutterAutoMaxSize, footprint above).
  std::string gutter_rule = "auto";
  double stretch_fraction = -1;  // < 0: the metric's default (param/parameterize_chart.h
                                 // defaultStretchFraction: linear 0.005, constant 0.05); else in
                                 // [kMinStretchFraction, kMaxStretchFraction]
  // Choose λ by measurement instead (the paper's §6 protocol: "for each model there is some value of
  // the fraction of geometric stretch that produces a parameterization with the lowest SAE"): bake
  // at the chosen size (with target_sae: the first size, chosen by the default λ's prediction) with
  // every λ of kTuneStretchFractions, measure each on kTuneSamples points drawn with a seed other
  // than `seed` (so the reported SAE is not the one the choice was made on), keep the lowest. A λ
  // whose try fails (or fails the atlas check) is skipped with a warning. Costs five more param
  // and five more pack, bake and SAE passes (the winner's texture is kept). Unreliable where a few samples carry most of the error
  // (docs/RESULTS.md, "Tuning λ per bake"). Not with an explicit stretch_fraction or the stretch
  // metric.
  bool tune_stretch_fraction = false;
  // How texel values are chosen: "point" (the signal at texel centres, the gutter continued:
  // bake/bake.h), "lsq" (then the values that minimize the bilinear reconstruction's L2 error over
  // the surface: bake/lsq_texels.h, warm-started from the point samples) or "auto" (default: lsq
  // with uv "keep" or "repack" and at sizes up to kLsqAutoMaxSize, point with "optimize" above). Under keep, stacked islands share texels,
  // and least squares gives each shared texel one value for every surface point on it; on the
  // bundled models with their own layouts, lsq lowered the SAE of both keep and repack by 25-50 %
  // (docs/RESULTS.md "UVs the target already has").
  std::string texels = "auto";
  // Where the UVs come from (docs/FORMAT.md §2): "optimize" (default: charts, parameterization and
  // packing of their own), "keep" (the target's TEXCOORD_0 as it is: its islands are the charts, no
  // parameterization or packing; stacked or mirrored islands are reported, not refused; every
  // coordinate must lie in [0, 1]) or "repack" (every TEXCOORD_0 island keeps its shape and seams
  // but is scaled by its signal error, the allocation of atlas/atlas.h, and packed again, possibly
  // rotated by a multiple of 90°). keep and repack need TEXCOORD_0 and take no charts option and no
  // stretch fraction (nor its tuning).
  std::string uv = "optimize";
  // Several maps in one atlas (docs/FORMAT.md §7): a comma-separated list of signal kinds (as
  // signal_kind; at least two and at most kMaxMaps, each kind once, no two filling the same
  // material slot), e.g.
  // "normal,basecolor". The charts, parameterization and packing optimize the sum of every map's
  // H̃ and IMT, each map weighted by the mean energy of all maps over its own (its energy at the
  // isometric map: Σ welsum(H̃)/4 for the linear metric, Σ tr(IMT) for the constant one), so that no
  // map dominates by its units; each map is baked into its own texture, texture-KIND.png (KIND with
  // ':' as '-'), filling its automatic material slot, and measured on its own (report.json `maps`).
  // "" (default): one map, signal_kind. Not with signal_kind, material_slot, target_sae or
  // tune_stretch_fraction.
  std::string maps;
  // Box filtering of each covered texel over s × s points of its square (bake/bake.h
  // TextureBakeOptions::supersample; with least-squares texels, s² quadrature points per texel):
  // 1..4, or 0 (default) for automatic: for a signal read from textures (basecolor, emissive, orm,
  // normalmap, texture:INDEX), with r = √(the source's texels per unit of surface / the atlas's),
  // least-squares texels take s = ceil(r) (at most 4), point texels s = 4 where r >= 3.5 and 1
  // otherwise (a box filter blurs what the texels can still hold); other signals 1. report.json
  // `supersample` says what was used.
  int supersample = 0;
  // How least-squares texels become 8-bit values: "aware" (default: among the 8-bit levels, the
  // choice of lowest reconstruction error, bake/lsq_texels.h LsqTexelOptions::quantize_bits: on the
  // bundled models 0–32 % lower SAE than "nearest" at 8 bits, docs/RESULTS.md "Quantization-aware
  // rounding") or "nearest" (each texel's nearest level). Point texels and 16-bit textures are
  // rounded to the nearest level either way.
  std::string rounding = "aware";
  // How a scene of several materials is laid out (docs/FORMAT.md §7.6): "scene" (default: every
  // triangle of every part in one atlas, one texture per map) or "material": the faces of each
  // material (a glTF target's primitives grouped by their material; the primitives without one form
  // one more group) get an atlas of their own, each charted, parameterized, packed at `size` (or
  // sized by target_sae on its own), baked into its own texture per map,
  // texture[-KIND]-material<M>.png (M the input's material index, "none" for no material), and
  // measured on its own (report.json `atlases`); each output material's slot names its own texture.
  // Every map must fill a material slot (what tells a renderer, and `sigparam eval`, which texture
  // a part uses). A target of one material (or no glTF materials) gets one atlas, as with "scene".
  std::string atlas_per = "scene";
  int threads = 1;            // worker threads inside this bake (results do not depend on it)
  uint64_t seed = 1;          // seed of the SAE evaluation's sample points
  int64_t max_faces = 2'000'000;     // refuse meshes with more faces (RESOURCE_EXHAUSTED)
  int max_size = 8192;               // refuse larger textures (RESOURCE_EXHAUSTED)
  // > 0: refuse (RESOURCE_EXHAUSTED) a bake whose estimated peak memory (pipeline/memory_estimate.h)
  // exceeds it, once the meshes are loaded and before any heavy stage; with target_sae the size
  // search stops below the first size that does not fit. Set by the server (--max-job-memory-mb).
  int64_t max_memory_bytes = 0;
  // How a normal signal is stored (docs/FORMAT.md §4): "tangent" (default), in the tangent frame
  // a renderer rebuilds from result.glb's NORMAL and TANGENT, with a normalTexture material; or
  // "object", object-space normals described only in asset.extras.signal (no material). The
  // optimizer's metric is the object-space normal's either way (docs/ARCHITECTURE.md "The metric").
  // Other signal kinds ignore it.
  std::string normal_space = "tangent";
  // true: result.glb names texture.png by a relative URI; false (default): the PNG is embedded in
  // result.glb (a buffer view). texture.png is an artifact either way (docs/FORMAT.md §7.1).
  bool external_textures = false;
  // The material slot of result.glb that the baked texture fills (docs/FORMAT.md §7.1): "auto"
  // (default: a tangent-space normal map is the normalTexture, a colour the baseColorTexture, an
  // object-space normal map or another attribute no slot), "none", "normal", "base-color",
  // "emissive" (both stored sRGB-encoded), "occlusion" (R), "metallic-roughness" (G roughness, B
  // metallic) or "orm" (R occlusion, G roughness, B metallic: both slots from the one texture).
  // A colour fits base-color or emissive; an attribute base-color / emissive / metallic-roughness /
  // orm with 3 channels (base-color also 4) and occlusion with any; a normal only normal, in tangent space.
  std::string material_slot = "auto";
  // The shot bound D of normal shooting (docs/FORMAT.md §5), a baker's cage distance: "5%" (default)
  // of the signal mesh's bounding-box diagonal, any "P%" (0 < P <= 100), or a distance in the
  // meshes' units ("0.02"). Recorded in asset.extras.signal.max_distance; a bake warns when more
  // than 1 % of its sample points find no hit within it (report.json `pairing`).
  std::string max_distance = "5%";
  // true (default): also write preview.png, the result beside its source from three views, drawn by
  // sigparam's own rasterizer (preview/preview.h, docs/FORMAT.md §7.4).
  bool preview = true;
};

// The largest texture size at which texels "auto" means least squares under uv "optimize". Up to
// 256² the solve adds at most about 0.4 s to a bake of the bundled models (lion-head: 0.16 s at
// 128², 0.35 s at 256²) and lowers the SAE by 22–42 %; at 512² it adds 1 s (a bake stage 5× the
// point samples'), more above (docs/RESULTS.md "Least-squares texels").
inline constexpr int kLsqAutoMaxSize = 256;

// The largest texture size at which gutter_rule "auto" means bilinear gutters. Up to 256² they
// lower the SAE of the bundled models by 0.1–29 % (5–29 % at 64–128²) and fit scenes that
// footprints do not
// (2CylinderEngine's 4,753 charts at 256²); at 1024² the engine's 4,753 charts packed 3.3× slower
// (pack 8.9 → 29.5 s: the free space between charts fragments) for an SAE 0.6 % higher.
inline constexpr int kBilinearGutterAutoMaxSize = 256;

// Whether a bake of a size×size texture packs with bilinear gutters (BakeOptions::gutter_rule,
// "auto" resolved).
inline bool bilinearGutters(BakeOptions const& o, int size) {
  return o.gutter_rule == "bilinear" || (o.gutter_rule == "auto" && size <= kBilinearGutterAutoMaxSize);
}

// Whether a bake of a size×size texture solves for least-squares texels (BakeOptions::texels,
// "auto" resolved).
inline bool leastSquaresTexels(BakeOptions const& o, int size) {
  return o.texels == "lsq" || (o.texels == "auto" && (o.uv != "optimize" || size <= kLsqAutoMaxSize));
}

// The most maps BakeOptions::maps may list.
inline constexpr size_t kMaxMaps = 8;

// Bounds of an explicit BakeOptions::stretch_fraction. Below the minimum the optimizer is free to
// shrink triangles whose signal is flat to (near) zero area, and the atlas check then refuses the
// result: the constant metric at λ = 0 left 12 flipped triangles on fandisk at 256.
inline constexpr double kMinStretchFraction = 0.001;
inline constexpr double kMaxStretchFraction = 100;

// The λ tried by BakeOptions::tune_stretch_fraction, and the number of SAE samples of each try.
inline constexpr double kTuneStretchFractions[] = {0.002, 0.005, 0.01, 0.02, 0.05, 0.1};
inline constexpr int64_t kTuneSamples = 200000;

struct BakeInputs {
  std::string mesh_bytes;    // the target mesh (GLB/glTF bytes; OFF/OBJ/PLY by name)
  std::string mesh_name;     // file name, used for error messages and the format
  std::string signal_bytes;  // the high-resolution mesh carrying the signal; empty = target itself
  std::string signal_name;
  // The folders a glTF's relative URIs (external buffers and images) are resolved in, confined to
  // them (docs/FORMAT.md §1); "" = the bytes must be self-contained (data: URIs, the GLB's BIN
  // chunk). A local bake reads the files there; the SDK's bakes pack the file and the files it
  // names into one self-contained GLB before the upload (mesh/gltf_pack.h), since a server reads
  // only the bytes it is given (and never sets these).
  std::string mesh_dir;
  std::string signal_dir;
};

// One output file of a bake: its file name and its bytes.
struct BakeArtifact {
  std::string name;   // e.g. "result.glb", "texture.png", "preview.png", "report.json"
  std::string bytes;
};

// Every artifact of a bake, in the order written (result.glb, texture.png, preview.png when
// BakeOptions::preview, report.json); the names
// are distinct file names without directories.
struct BakeOutputs {
  std::vector<BakeArtifact> artifacts;

  // The bytes of the artifact `name`, or nullptr when the bake wrote none of that name.
  std::string const* find(std::string_view name) const {
    for (BakeArtifact const& a : artifacts)
      if (a.name == name) return &a.bytes;
    return nullptr;
  }
  void add(std::string name, std::string bytes) {
    artifacts.push_back({std::move(name), std::move(bytes)});
  }
};

}  // namespace sigparam
