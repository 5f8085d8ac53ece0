#include "local_commands.h"

#include "progress_bar.h"

#include <chrono>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <Eigen/SVD>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sigparam/image/png_io.h"
#include "sigparam/charts/chart.h"
#include "sigparam/eval/atlas_check.h"
#include "sigparam/eval/sae.h"
#include "sigparam/mesh/gltf_pack.h"
#include "sigparam/mesh/mesh_io.h"
#include "sigparam/metric/energy.h"
#include "sigparam/metric/face_tensors.h"
#include "sigparam/mesh/topology.h"
#include "sigparam/pipeline/bake.h"
#include "sigparam/signal/normal_shooting.h"
#include "sigparam/signal/signal_extras.h"
#include "sigparam/signal/signal_spec.h"
#include "sigparam/signal/texture_signal.h"
#include "sigparam/signal/vertex_attribute_signal.h"
#include "sigparam/util/allocator.h"
#include "sigparam/util/parallel.h"

#include <unistd.h>

namespace sigparam::cli {
namespace {

[[noreturn]] void fail(std::string const& msg, int code = 1) {
  std::cerr << "sigparam: " << msg << "\n";
  throw ExitCode{code};
}

// repair = false for results under evaluation: they are measured as they are.
// images: also read the bytes of the file's images (LoadedMesh::images).
LoadedMesh loadOrFail(std::string const& path, std::string const& what, bool repair = true,
                      bool images = false) {
  MeshLoadOptions options;
  options.repair = repair;
  options.gltf.load_images = images;
  Result<LoadedMesh> m = loadMeshFile(path, options);
  if (!m) fail(what + " " + path + ": " + m.status().message(), 1);
  for (auto const& w : m->warnings) std::cerr << "sigparam: warning: " << path << ": " << w << "\n";
  return std::move(m).value();
}

// The signal on `target`: shot from the mesh at signal_path, or the target's own attribute.
std::unique_ptr<Signal> makeSignalOrFail(Mesh const& target, std::string const& signal_path,
                                         SignalSpec const& spec, LoadedMesh* keep_high,
                                         ShootingOptions const& shooting = {}) {
  if (signal_path.empty() && spec.fromMaterial())
    fail("signal '" + spec.kindString() + "' needs --signal: the textured mesh the bake read it from (the "
         "result's own material holds the baked texture, not the source's)", 2);
  if (signal_path.empty()) {
    // A colour bake's result keeps the target's own colours as _COLOR_0 (docs/FORMAT.md §7.1).
    Mesh with_colours;
    Mesh const* own = &target;
    if (spec.kind == SignalKind::kColor && !target.hasAttribute("COLOR_0") && target.hasAttribute("_COLOR_0")) {
      with_colours = target;
      with_colours.attributes["COLOR_0"] = target.attributes.at("_COLOR_0");
      own = &with_colours;
    }
    Result<std::unique_ptr<Signal>> s = makeVertexAttributeSignal(*own, spec);
    if (!s) fail("signal: " + s.status().message());
    return std::move(s).value();
  }
  if (spec.fromMaterial()) {  // read from the source's glTF material (its textures loaded)
    *keep_high = loadOrFail(signal_path, "signal", /*repair=*/true, /*images=*/true);
    Result<std::shared_ptr<SurfaceValues const>> values = makeMaterialValues(*keep_high, spec);
    if (!values) fail("signal: " + values.status().message());
    Result<std::unique_ptr<Signal>> s = makeShotSignal(target, keep_high->mesh, *values, defaultEncoding(spec, 3), shooting);
    if (!s) fail("signal: " + s.status().message());
    return std::move(s).value();
  }
  *keep_high = loadOrFail(signal_path, "signal");
  Result<std::unique_ptr<Signal>> s = makeShotSignal(target, keep_high->mesh, spec, shooting);
  if (!s) fail("signal: " + s.status().message());
  return std::move(s).value();
}

}  // namespace

void printReportWarnings(std::string const& report_json) {
  nlohmann::json const r = nlohmann::json::parse(report_json, nullptr, false);
  if (!r.is_object() || !r.contains("warnings") || !r["warnings"].is_array()) return;
  for (auto const& w : r["warnings"])
    if (w.is_string()) std::cerr << "sigparam: warning: " << w.get<std::string>() << "\n";
}

std::string folderOf(std::string const& path) {
  std::filesystem::path const dir = std::filesystem::path(path).parent_path();
  return dir.empty() ? std::string(".") : dir.string();
}

bool readFile(std::string const& path, std::string& out, std::string& err) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    err = "cannot open " + path;
    return false;
  }
  std::ostringstream ss;
  ss << f.rdbuf();
  out = ss.str();
  return true;
}

bool writeFile(std::string const& path, std::string const& data, std::string& err) {
  std::string const tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) {
      err = "cannot write " + tmp;
      return false;
    }
    f.write(data.data(), static_cast<std::streamsize>(data.size()));
    if (!f) {
      err = "cannot write " + tmp;
      return false;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    err = "cannot rename " + tmp + " to " + path + ": " + ec.message();
    return false;
  }
  return true;
}

// ------------------------------------------------------------------------------------ bake
CLI::App* addBakeCommand(CLI::App& app, BakeCliArgs& a) {
  CLI::App* c = app.add_subcommand("bake", "Parameterize LOW for the signal of HIGH, pack, bake the texture");
  c->add_option("LOW", a.mesh_path, "Target mesh (GLB, glTF, OFF, OBJ, PLY)")->required();
  c->add_option("--signal", a.signal_path,
                "Mesh carrying the signal (normal shooting); default: the target's own attribute");
  c->add_option("--signal-kind", a.options.signal_kind, "normal | normalmap | color | basecolor | emissive | orm | texture:INDEX | attribute:NAME")
      ->capture_default_str();
  c->add_option("--metric", a.options.metric, "linear | constant | stretch")->capture_default_str();
  c->add_option("--charts", a.options.charts, "auto | uv | components | attribute:NAME")
      ->capture_default_str();
  c->add_option("--size", a.options.size, "Texture size N (N×N texels); default 512 unless --target-sae");
  c->add_option("--target-sae", a.options.target_sae,
                "Choose the smallest power-of-two size predicted within 30 % of this RMS error, then measured: one size up while it misses");
  c->add_option("--bits", a.options.bits, "8 or 16 bits per channel")->capture_default_str();
  c->add_option("--gutter", a.options.gutter, "Gutter between charts, in texels")->capture_default_str();
  c->add_option("--stretch-fraction", a.options.stretch_fraction,
                "Weight of normalized geometric stretch in the signal metrics, 0.001..100 (default: 0.005 linear, 0.05 constant)");
  c->add_option("--texels", a.options.texels,
                "point: the signal at texel centres; lsq: least-squares texel values (lowest bilinear error over "
                "the surface); auto: lsq with --uv keep or repack and at sizes up to 256, point above")
      ->capture_default_str()->check(CLI::IsMember({"auto", "point", "lsq"}));
  c->add_option("--maps", a.options.maps,
                "Several maps in one atlas, e.g. normal,basecolor (signal kinds, comma-separated): the atlas "
                "serves their sum, each normalized by its own energy; one texture-KIND.png per map, each in "
                "its material slot");
  c->add_option("--supersample", a.options.supersample,
                "Average each covered texel over S x S points, 1..4; 0 = automatic (a textured source finer "
                "than the atlas: from the ratio of texel densities)")
      ->capture_default_str()->check(CLI::Range(0, 4));
  c->add_option("--rounding", a.options.rounding,
                "aware: 8-bit least-squares texels chosen among the levels for the least reconstruction error; "
                "nearest: each rounded to its nearest level")
      ->capture_default_str()->check(CLI::IsMember({"aware", "nearest"}));
  c->add_option("--uv", a.options.uv,
                "optimize: charts and UVs of sigparam's own; keep: bake onto the target's TEXCOORD_0 as it is "
                "(stacked and mirrored islands allowed, UVs in [0,1]); repack: keep every TEXCOORD_0 island's "
                "shape, scale it by its signal error and pack again")
      ->capture_default_str()->check(CLI::IsMember({"optimize", "keep", "repack"}));
  c->add_option("--atlas-per", a.options.atlas_per,
                "scene: one atlas for every part of the target; material: one atlas (and one texture per map, "
                "texture-material<M>.png) per material of the glTF target, each in its material's slot")
      ->capture_default_str()->check(CLI::IsMember({"scene", "material"}));
  c->add_option("--gutter-rule", a.options.gutter_rule,
                "bilinear (--gutter >= 2): no texel read by bilinear lookups in two charts, --gutter - 2 "
                "between what they read (more texels for the charts at small sizes); footprint: --gutter "
                "texels between the texels two charts' triangles meet (the rule before 2026-12-24); auto: "
                "bilinear at sizes up to 256, footprint above (packing many charts is slower with bilinear)")
      ->capture_default_str()->check(CLI::IsMember({"auto", "footprint", "bilinear"}));
  c->add_option("--chart-count", a.options.chart_count,
                "fixed: the automatic segmentation's chart count; budget: also try fewer charts (each "
                "parameterized and packed at --size) and keep the count whose predicted SAE, gutters "
                "included, is lowest (for small textures; not with --target-sae)")
      ->capture_default_str()->check(CLI::IsMember({"fixed", "budget"}));
  c->add_flag("--tune-stretch-fraction", a.options.tune_stretch_fraction,
              "Choose the stretch fraction by measured SAE: bake with each of 0.002..0.1, keep the lowest (2-6x slower)");
  a.options.threads = 0;  // the CLI uses every core by default (a server caps it to its share)
  c->add_option("--threads", a.options.threads,
                "Worker threads, 0 = all cores (with --server: the server's share, which caps any request); results do not depend on it")
      ->capture_default_str();
  c->add_option("--seed", a.options.seed, "Seed of the SAE sample points")->capture_default_str();
  c->add_option("--max-size", a.options.max_size, "Largest texture size allowed")->capture_default_str();
  c->add_option("--max-faces", a.options.max_faces,
                "Refuse a target or signal mesh with more triangles (with --server: capped by the server's limit)")
      ->capture_default_str()
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 40));
  c->add_option("--normal-space", a.options.normal_space,
                "tangent | object: a normal map in the tangent frame of result.glb's NORMAL/TANGENT "
                "(a normalTexture), or object space (described in asset.extras only)")
      ->check(CLI::IsMember({"tangent", "object"}))
      ->capture_default_str();
  c->add_flag("--external-textures", a.options.external_textures,
              "result.glb names texture.png by a relative URI instead of embedding it");
  c->add_option("--material-slot", a.options.material_slot,
                "The slot of result.glb's material the texture fills: auto (normalTexture for a "
                "tangent-space normal map, baseColorTexture for a colour), none, normal, base-color, "
                "emissive, occlusion, metallic-roughness or orm (R occlusion, G roughness, B metallic)")
      ->check(CLI::IsMember({"auto", "none", "normal", "base-color", "emissive", "occlusion", "metallic-roughness", "orm"}))
      ->capture_default_str();
  c->add_option("--max-distance", a.options.max_distance,
                "Shot bound of the transfer from --signal (a baker's cage distance): P% of the signal "
                "mesh's bounding-box diagonal, or a distance in the meshes' units")
      ->capture_default_str();
  c->add_flag("!--no-preview", a.options.preview,
              "Do not draw preview.png (the result beside its source, from three views)");
  c->add_option("-o,--out", a.out_dir, "Output directory (result.glb, texture.png, preview.png, report.json)")
      ->required();
  c->add_option("--server", a.server, "Bake through a sigparam server at HOST:PORT");
  c->add_option("--token", a.token, "Bearer token for the server (or env SIGPARAM_TOKEN)");
  c->add_option("--tls-ca", a.tls_ca, "PEM CA bundle: connect with TLS");
  c->add_option("--tls-cert", a.tls_cert, "PEM client certificate (mTLS)");
  c->add_option("--tls-key", a.tls_key, "PEM client key (mTLS)");
  c->add_flag("-q,--quiet", a.quiet, "No progress output");
  return c;
}

int runLocalBake(BakeCliArgs const& a) {
  // The idle core faults in the heap while this one reads and parses the inputs
  // (util/allocator.h); it stops when the load stage ends.
  uint64_t input_bytes = 0;
  for (std::string const& path : {a.mesh_path, a.signal_path}) {
    std::error_code size_error;
    uintmax_t const size = path.empty() ? 0 : std::filesystem::file_size(path, size_error);
    if (!size_error) input_bytes += size;
  }
  HeapPrefault prefault(prefaultBytesFor(input_bytes));
  BakeInputs in;
  std::string err;
  if (!readFile(a.mesh_path, in.mesh_bytes, err)) fail(err);
  in.mesh_name = std::filesystem::path(a.mesh_path).filename().string();
  in.mesh_dir = folderOf(a.mesh_path);
  if (!a.signal_path.empty()) {
    if (!readFile(a.signal_path, in.signal_bytes, err)) fail(err);
    in.signal_name = std::filesystem::path(a.signal_path).filename().string();
    in.signal_dir = folderOf(a.signal_path);
  }
  Result<BakeOutputs> out = [&] {
    ProgressBar bar(a.quiet);
    return bake(in, a.options, [&bar, &prefault](Progress const& p) {
      if (p.stage != "load") prefault.stop();  // the signal's hierarchy builds its subtrees in parallel
      bar.update(p.stage, p);
      return true;
    });
  }();
  if (!out) fail(out.status().toString());
  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  if (ec) fail("cannot create " + a.out_dir + ": " + ec.message());
  namespace fs = std::filesystem;
  for (BakeArtifact const& art : out->artifacts) {
    if (!writeFile((fs::path(a.out_dir) / art.name).string(), art.bytes, err)) fail(err);
  }
  std::string const* report = out->find("report.json");
  if (report) printReportWarnings(*report);
  if (!a.quiet && report) {
    nlohmann::json r = nlohmann::json::parse(*report);
    std::string names;
    for (BakeArtifact const& art : out->artifacts) names += (names.empty() ? "" : ",") + art.name;
    std::fprintf(stderr, "wrote %s/{%s}: %d charts, %dx%d, SAE %.6g (predicted %.6g), %.2f s\n",
                 a.out_dir.c_str(), names.c_str(), r["charts"].get<int>(), r["size"][0].get<int>(),
                 r["size"][1].get<int>(), r["sae"]["measured"].get<double>(),
                 r["sae"]["predicted"].get<double>(), r["seconds"]["total"].get<double>());
  }
  return 0;
}

// ------------------------------------------------------------------------------------ pack
void addPackCommand(CLI::App& app) {
  struct Args {
    std::string in, out;
  };
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand(
      "pack", "Pack a glTF and the files it names (buffers, images) into one self-contained GLB, as "
              "`bake --server` does before an upload (docs/FORMAT.md §1)");
  c->add_option("GLTF", a->in, "glTF (.gltf or .glb); its URIs are read in its folder, never outside it")->required();
  c->add_option("-o,--output", a->out, "The GLB to write")->required();
  c->callback([a]() {
    std::string bytes, err;
    if (!readFile(a->in, bytes, err)) fail(err, 2);
    Result<std::string> glb =
        packGltf(bytes, folderOf(a->in), std::filesystem::path(a->in).filename().string());
    if (!glb) fail(glb.status().toString());
    if (!writeFile(a->out, *glb, err)) fail(err);
  });
}

// ------------------------------------------------------------------------------------ analyze
namespace {

// --threads of the local measurements (analyze, eval): 0, the default, is every core.
void addThreadsOption(CLI::App* c, int& threads) {
  c->add_option("--threads", threads, "Worker threads, 0 = all cores; results do not depend on it")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

}  // namespace

void addAnalyzeCommand(CLI::App& app) {
  struct Args {
    std::string mesh, signal, kind = "normal", metric = "linear";
    bool json = false;
    int threads = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand(
      "analyze", "Energies and predicted SAE of an existing atlas (a mesh with TEXCOORD_0), per UV island");
  c->add_option("MESH", a->mesh, "Mesh with TEXCOORD_0")->required();
  c->add_option("--signal", a->signal, "Mesh carrying the signal; default: the mesh's own attribute");
  c->add_option("--signal-kind", a->kind, "normal | normalmap | color | basecolor | emissive | orm | texture:INDEX | attribute:NAME")->capture_default_str();
  c->add_option("--metric", a->metric, "Metric shown first: linear | constant | stretch")
      ->capture_default_str();
  c->add_flag("--json", a->json, "Print JSON");
  addThreadsOption(c, a->threads);
  c->callback([a]() {
    int const threads = resolveThreads(a->threads);
    auto metric = parseMetric(a->metric);
    if (!metric) fail("--metric: '" + a->metric + "' is not linear, constant or stretch", 2);
    Result<SignalSpec> spec = parseSignalSpec(a->kind);
    if (!spec) fail("--signal-kind: " + spec.status().message(), 2);
    LoadedMesh target = loadOrFail(a->mesh, "mesh");
    Mesh const& mesh = target.mesh;
    if (!mesh.hasUV()) fail("mesh " + a->mesh + " has no TEXCOORD_0 to analyze");
    LoadedMesh high;
    ShootingOptions shooting;
    shooting.threads = threads;
    std::unique_ptr<Signal> signal = makeSignalOrFail(mesh, a->signal, *spec, &high, shooting);
    TensorOptions to;
    to.threads = threads;
    Result<FaceTensors> t = computeFaceTensors(mesh, *signal, to);
    if (!t) fail(t.status().toString());
    Result<ChartSet> islands = chartsFromUvIslands(mesh);
    if (!islands) fail(islands.status().toString());
    std::vector<int> sizes;
    for (int n = 64; n <= 4096; n *= 2) sizes.push_back(n);
    FaceAdjacency const adjacency = faceAdjacency(mesh, {}, /*uv_seams=*/true);
    FaceAdjacency const welded = faceAdjacency(mesh);
    auto describe = [&](std::vector<int> const& faces) {
      nlohmann::json j;
      j["faces"] = faces.size();
      for (Metric m : {Metric::kLinear, Metric::kConstant, Metric::kStretch}) {
        j["energy"][metricName(m)] = chartEnergy(m, *t, mesh, faces).energy;
      }
      for (int n : sizes) {
        SaePrediction const p = predictedSae(*t, mesh, faces, n, n, &adjacency, &welded);
        j["predicted_sae"][std::to_string(n)] = p.rms;
        j["predicted_sae_with_kinks"][std::to_string(n)] = p.rms_with_kinks;
      }
      return j;
    };
    std::vector<int> all(mesh.numFaces());
    for (int f = 0; f < mesh.numFaces(); ++f) all[f] = f;
    nlohmann::json out;
    out["total"] = describe(all);
    out["total"]["charts"] = islands->count;
    out["metric"] = metricName(*metric);
    out["signal"] = spec->kindString();
    out["charts"] = nlohmann::json::array();
    for (auto const& faces : chartFaceLists(*islands)) out["charts"].push_back(describe(faces));
    if (a->json) {
      std::cout << out.dump(2) << "\n";
      return;
    }
    std::string const mname = metricName(*metric);
    auto row = [&](std::string const& label, nlohmann::json const& j) {
      std::printf("%-8s %8d  %-10s %.6g  (linear %.6g, constant %.6g, stretch %.6g)\n", label.c_str(),
                  j["faces"].get<int>(), mname.c_str(), j["energy"][mname].get<double>(),
                  j["energy"]["linear"].get<double>(), j["energy"]["constant"].get<double>(),
                  j["energy"]["stretch"].get<double>());
    };
    std::printf("%-8s %8s  energy\n", "chart", "faces");
    for (size_t c = 0; c < out["charts"].size(); ++c) row(std::to_string(c), out["charts"][c]);
    row("total", out["total"]);
    std::printf("\npredicted RMS SAE (%s signal; the paper's Taylor term, bake's sae.predicted_taylor) for N×N textures:\n",
                spec->kindString().c_str());
    for (int n : sizes) {
      std::printf("  %5d  %.6g\n", n, out["total"]["predicted_sae"][std::to_string(n)].get<double>());
    }
  });
}

// ------------------------------------------------------------------------------------ eval
namespace {

// eval --per-face: per face its area, texel area, samples, measured ∫ error² dA, and the two
// predicted terms in texel coordinates (metric/energy.h): the Taylor term R_f/16 and its half of
// the kink term of its interior edges.
// A material slot by its option name (BakeOptions::material_slot, asset.extras.signal.slot).
GltfWriteOptions::Material slotByName(std::string const& name) {
  using M = GltfWriteOptions::Material;
  if (name == "normal") return M::kNormal;
  if (name == "base-color") return M::kBaseColor;
  if (name == "emissive") return M::kEmissive;
  if (name == "occlusion") return M::kOcclusion;
  if (name == "metallic-roughness") return M::kMetallicRoughness;
  if (name == "orm") return M::kOrm;
  return M::kNone;
}

void writePerFaceCsv(std::string const& path, Mesh const& mesh, Signal const& truth, Image const& image,
                     SaeResult const& sae, int threads) {
  TensorOptions to;
  to.fit_points = kBakeFitPoints;
  to.threads = threads;
  Result<FaceTensors> t = computeFaceTensors(mesh, truth, to);
  if (!t) fail("--per-face: " + t.status().toString());
  std::vector<int> all(mesh.numFaces());
  for (int f = 0; f < mesh.numFaces(); ++f) all[f] = f;
  double const W = image.width, H = image.height;
  FaceAdjacency const adj = faceAdjacency(mesh, {}, /*uv_seams=*/true);
  std::vector<double> kink;
  kinkEnergy(*t, mesh, all, W, H, &kink, &adj);
  std::ostringstream csv;
  csv.precision(9);
  csv << "face,area,texel_area,anisotropy,border_edges,samples,measured,taylor,kink\n";
  for (int f = 0; f < mesh.numFaces(); ++f) {
    Eigen::Matrix2d const U = faceUvEdges(mesh, f, W, H);
    double anisotropy = 0;
    if (U.determinant() != 0 && t->area[f] > 0) {
      Eigen::JacobiSVD<Eigen::Matrix2d> svd(t->X[f] * U.inverse());
      anisotropy = svd.singularValues()[0] / svd.singularValues()[1];
      if (!std::isfinite(anisotropy)) anisotropy = 0;  // a degenerate canonical frame
    }
    int border = 0;
    for (int i = 0; i < 3; ++i) border += adj.neighbour[f][i] < 0;
    csv << f << ',' << t->area[f] << ',' << 0.5 * std::abs(U.determinant()) << ',' << anisotropy << ','
        << border << ',' << sae.face_samples[f] << ',' << sae.face_error[f] << ','
        << faceEnergyTerm(Metric::kLinear, *t, f, U) / 16 << ',' << kink[f] << '\n';
  }
  std::string err;
  if (!writeFile(path, csv.str(), err)) fail(err);
}

}  // namespace

void addEvalCommand(CLI::App& app) {
  struct Args {
    std::string result, texture, signal, kind;
    int64_t samples = 200000;
    uint64_t seed = 1;
    bool json = false;
    bool breakdown = false;
    std::string per_face;
    std::string frame = "three";
    double max_distance = -1;
    std::string map;
    int threads = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand(
      "eval", "Measure the SAE of a result (glTF + PNG) against the signal (docs/FORMAT.md §6)");
  c->add_option("RESULT", a->result, "Result mesh with TEXCOORD_0 (GLB/glTF)")->required();
  c->add_option("--texture", a->texture, "PNG; default: asset.extras.signal.texture next to RESULT");
  c->add_option("--signal", a->signal, "Mesh carrying the signal; default: the result's own attribute");
  c->add_option("--signal-kind", a->kind, "normal | normalmap | color | basecolor | emissive | orm | texture:INDEX | attribute:NAME; default: from asset.extras.signal");
  c->add_option("--map", a->map,
                "With a result of several maps (bake --maps): measure the map of this kind (asset.extras.maps) "
                "instead of the first");
  c->add_option("--samples", a->samples, "Number of surface sample points")->capture_default_str();
  c->add_option("--seed", a->seed, "Seed of the sample points")->capture_default_str();
  c->add_flag("--json", a->json, "Print JSON");
  c->add_option("--frame", a->frame,
                "three | mikktspace: where a tangent-space map's frame is rebuilt when it is decoded "
                "(docs/FORMAT.md §4; bakes use three.js's)")
      ->check(CLI::IsMember({"three", "mikktspace"}))
      ->capture_default_str();
  c->add_option("--max-distance", a->max_distance,
                "Shot bound D with --signal, in the meshes' units; default: the bake's, from "
                "asset.extras.signal.max_distance (else 5 % of the signal mesh's diagonal)");
  c->add_flag("--breakdown", a->breakdown,
              "Also split the error by distance (texels) to the nearest interior edge or chart border");
  c->add_option("--per-face", a->per_face,
                "Write a CSV with one row per face: measured and predicted integrated squared error");
  addThreadsOption(c, a->threads);
  c->callback([a]() {
    int const threads = resolveThreads(a->threads);
    LoadedMesh result = loadOrFail(a->result, "result", /*repair=*/false, /*images=*/true);
    Mesh const& mesh = result.mesh;
    if (!mesh.hasUV()) fail("result " + a->result + " has no TEXCOORD_0");
    Result<std::optional<SignalExtras>> declared = readSignalExtras(result.asset_extras_json, a->map);
    if (!declared) fail("result " + a->result + ": " + declared.status().message(), 2);
    SignalExtras const sig = declared->value_or(SignalExtras{});
    std::string kind = a->kind.empty() ? sig.spec.kindString() : a->kind;
    if (!a->map.empty() && !a->kind.empty() && a->kind != a->map) fail("--map " + a->map + " and --signal-kind " + a->kind + ": give one", 2);
    Result<SignalSpec> spec = parseSignalSpec(kind);
    if (!spec) fail("signal kind: " + spec.status().message(), 2);
    // The texture: --texture, else the image embedded in the result (asset.extras.signal.image),
    // else the file asset.extras.signal.texture names (docs/FORMAT.md §4); a result with one atlas per
    // material (asset.extras.signal.atlas_per) reads each part's texture from its material's slot.
    std::vector<Image> images;
    std::vector<int> face_texture(size_t(mesh.numFaces()), 0);
    std::string texture = a->texture;
    auto decodeOrFail = [&](std::string const& png, std::string const& what) {
      Result<Image> image = decodePng(png);
      if (!image) fail("texture " + what + ": " + image.status().message());
      images.push_back(std::move(image).value());
    };
    if (!texture.empty() && sig.atlas_per == "material")
      fail("--texture: " + a->result + " has one atlas per material (asset.extras.signal.atlas_per), each "
           "part its own material's texture; one --texture would measure every part against one atlas",
           2);
    if (texture.empty() && sig.atlas_per == "material") {
      if (!a->per_face.empty()) fail("--per-face: not for a result of one atlas per material", 2);
      Result<std::vector<int>> slot_images = slotImages(result, slotByName(sig.slot));
      if (!slot_images) fail("result " + a->result + ": " + slot_images.status().message(), 2);
      std::map<int, int> position;  // image of the file -> entry of `images`
      for (int f = 0; f < mesh.numFaces(); ++f) {
        int const p = size_t(f) < mesh.face_primitive.size() ? mesh.face_primitive[size_t(f)] : -1;
        int const image = p >= 0 && size_t(p) < slot_images->size() ? (*slot_images)[size_t(p)] : -1;
        if (image < 0)
          fail("result " + a->result + ": face " + std::to_string(f) + "'s material has no " + sig.slot +
                   " texture (asset.extras.signal.atlas_per is material)",
               2);
        auto [it, added] = position.emplace(image, static_cast<int>(images.size()));
        if (added) {
          GltfImageInfo const& info = result.images[size_t(image)];
          std::string png = info.bytes, err;
          std::string const what = info.uri.empty() ? a->result + " image " + std::to_string(image)
                                                    : (std::filesystem::path(a->result).parent_path() / info.uri).string();
          if (png.empty() && info.uri.empty()) fail("result " + a->result + ": " + what + " holds no bytes", 2);
          if (png.empty() && !readFile(what, png, err)) fail(err);
          decodeOrFail(png, what);
        }
        face_texture[size_t(f)] = it->second;
      }
      texture = std::to_string(images.size()) + " atlases of " + a->result;
    } else {
      std::string png, err;
      if (texture.empty() && sig.image >= 0) {
        if (size_t(sig.image) >= result.images.size() || result.images[size_t(sig.image)].bytes.empty())
          fail("result " + a->result + ": asset.extras.signal.image " + std::to_string(sig.image) +
                   " is not an image of the file",
               2);
        texture = a->result + " image " + std::to_string(sig.image);
        png = result.images[size_t(sig.image)].bytes;
      } else {
        if (texture.empty()) {
          if (sig.texture.empty()) fail("no --texture and no asset.extras.signal.texture in " + a->result, 2);
          texture = (std::filesystem::path(a->result).parent_path() / sig.texture).string();
        }
        if (!readFile(texture, png, err)) fail(err);
      }
      decodeOrFail(png, texture);
    }
    Image const* const image = &images[0];
    LoadedMesh high;
    ShootingOptions shooting;  // the bake's bound, so that the truth is shot the same way
    shooting.max_distance = a->max_distance >= 0 ? a->max_distance : sig.max_distance;
    shooting.threads = threads;
    std::unique_ptr<Signal> truth = makeSignalOrFail(mesh, a->signal, *spec, &high, shooting);
    Result<SignalEncoding> enc = declaredEncoding(sig, *spec, truth->channels());
    if (!enc) fail("result " + a->result + ": " + enc.status().message(), 2);
    SaeOptions so;
    so.samples = a->samples;
    so.seed = a->seed;
    so.breakdown = a->breakdown;
    so.per_face = !a->per_face.empty();
    so.threads = threads;
    // A tangent-space map is decoded to object space with the result's NORMAL and TANGENT.
    so.tangent_space = spec->kind == SignalKind::kNormal && sig.normal_space == "tangent";
    so.frame = a->frame == "mikktspace" ? FrameRule::kMikkTSpace : FrameRule::kThreeJs;
    std::vector<Image const*> textures;
    for (Image const& i : images) textures.push_back(&i);
    Result<SaeResult> sae = measureSae(mesh, textures, face_texture, *enc, *truth, so);
    if (!sae) fail(sae.status().toString());
    if (!a->per_face.empty()) writePerFaceCsv(a->per_face, mesh, *truth, *image, *sae, threads);
    // Each atlas checked on its own faces (atlases of different materials share UV space); the
    // counts summed, coverage, utilization and stretch the atlases' means (by texels, by area).
    AtlasCheck check;
    if (images.size() == 1) {
      check = checkAtlas(mesh, image->width, image->height, {threads});
    } else {
      std::vector<std::vector<int>> faces(images.size());
      for (int f = 0; f < mesh.numFaces(); ++f) faces[size_t(face_texture[size_t(f)])].push_back(f);
      double texels = 0, area = 0;
      std::vector<double> part_area(images.size(), 0);
      for (size_t t = 0; t < images.size(); ++t) {
        texels += double(images[t].width) * images[t].height;
        for (int f : faces[t]) part_area[t] += faceArea(mesh, f);
        area += part_area[t];
      }
      for (size_t t = 0; t < images.size(); ++t) {
        AtlasCheck const c = checkAtlas(subMesh(mesh, faces[t]), images[t].width, images[t].height, {threads});
        double const share = double(images[t].width) * images[t].height / texels;
        check.has_uv = t == 0 ? c.has_uv : check.has_uv && c.has_uv;
        check.non_finite += c.non_finite;
        check.charts += c.charts;
        check.flipped_triangles += c.flipped_triangles;
        check.degenerate_triangles += c.degenerate_triangles;
        check.overlapping_texels += c.overlapping_texels;
        check.out_of_range_uvs += c.out_of_range_uvs;
        check.coverage += share * c.coverage;
        check.utilization += share * c.utilization;
        check.stretch += area > 0 ? part_area[t] / area * c.stretch : 0;
      }
    }
    nlohmann::json out;
    out["sae_rms"] = sae->rms;
    out["sae_max"] = sae->max;
    out["samples"] = sae->samples;
    out["size"] = {image->width, image->height};
    if (images.size() > 1) {
      out["atlases"] = images.size();
      nlohmann::json sizes = nlohmann::json::array();
      for (Image const& i : images) sizes.push_back({i.width, i.height});
      out["sizes"] = sizes;  // `size` is the first atlas's
    }
    out["signal"] = spec->kindString();
    out["charts"] = check.charts;
    out["flipped_triangles"] = check.flipped_triangles;
    out["overlapping_texels"] = check.overlapping_texels;
    out["out_of_range_uvs"] = check.out_of_range_uvs;
    out["coverage"] = check.coverage;
    out["utilization"] = check.utilization;
    out["stretch"] = check.stretch;
    out["valid"] = check.valid();
    if (a->breakdown) {
      nlohmann::json bands = nlohmann::json::array();
      for (SaeBand const& b : sae->bands) {
        nlohmann::json j;
        j["edge"] = b.border ? "border" : "interior";
        j["from"] = b.min_distance;
        j["to"] = std::isfinite(b.max_distance) ? nlohmann::json(b.max_distance) : nlohmann::json();
        j["area_fraction"] = b.area_fraction;
        j["error_share"] = b.error_share;
        j["rms"] = b.rms;
        bands.push_back(j);
      }
      out["breakdown"] = bands;
      nlohmann::json worst = nlohmann::json::array();
      for (size_t i = 0; i < sae->worst_shares.size(); ++i) {
        worst.push_back({{"fraction", kSaeWorstFractions[i]}, {"error_share", sae->worst_shares[i]}});
      }
      out["worst_samples"] = worst;
    }
    if (a->json) {
      std::cout << out.dump(2) << "\n";
    } else {
      std::string sizes;
      for (Image const& i : images) sizes += (sizes.empty() ? "" : ", ") + std::to_string(i.width) + "x" + std::to_string(i.height);
      std::printf("SAE rms %.6g  max %.6g  (%lld samples, %s%s)\n", sae->rms, sae->max,
                  static_cast<long long>(sae->samples), images.size() > 1 ? "atlases " : "", sizes.c_str());
      std::printf("charts %d  flipped %lld  overlapping texels %lld  out-of-range UVs %lld\n",
                  check.charts, static_cast<long long>(check.flipped_triangles),
                  static_cast<long long>(check.overlapping_texels),
                  static_cast<long long>(check.out_of_range_uvs));
      std::printf("coverage %.4f  utilization %.4f  L2 stretch %.4f  %s\n", check.coverage,
                  check.utilization, check.stretch, check.valid() ? "valid" : "INVALID");
      if (a->breakdown) {
        std::printf("nearest edge  distance (texels)  area    error share  rms\n");
        for (SaeBand const& b : sae->bands) {
          char range[48];
          if (std::isfinite(b.max_distance)) {
            std::snprintf(range, sizeof range, "%.1f - %.1f", b.min_distance, b.max_distance);
          } else {
            std::snprintf(range, sizeof range, "%.1f -", b.min_distance);
          }
          std::printf("%-13s %-17s %6.3f  %6.3f       %.4g\n", b.border ? "chart border" : "interior",
                      range, b.area_fraction, b.error_share, b.rms);
        }
        for (size_t i = 0; i < sae->worst_shares.size(); ++i) {
          std::printf("worst %g %% of the samples: %.3f of the squared error\n",
                      100 * kSaeWorstFractions[i], sae->worst_shares[i]);
        }
      }
    }
    if (!check.valid()) throw ExitCode{3};
  });
}

}  // namespace sigparam::cli
