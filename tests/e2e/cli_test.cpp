// End-to-end tests of the `sigparam` CLI on real files: analyze, bake and eval.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/mesh/gltf_test_util.h"
#include "sigparam/image/png_io.h"
#include "sigparam/eval/atlas_check.h"
#include "sigparam/eval/sae.h"
#include "sigparam/mesh/gltf_io.h"
#include "sigparam/mesh/mesh_io.h"
#include "sigparam/param/parameterize_chart.h"
#include "sigparam/pipeline/bake.h"

namespace fs = std::filesystem;

namespace sigparam {
namespace {

struct CliRun {
  int code;
  std::string out;
};

// Runs a shell command; `out` is what it wrote to stdout.
CliRun runCommand(std::string const& cmd) {
  CliRun r{0, ""};
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Runs the CLI; `out` is its stdout, and also its stderr with `with_stderr`.
CliRun run(std::string const& args, bool with_stderr = false) {
  return runCommand(std::string(SIGPARAM_CLI_PATH) + " " + args + (with_stderr ? " 2>&1" : " 2>/dev/null"));
}

CliRun validate(fs::path const& file);

// `args` fails (non-zero exit) with `expected` in its output (stdout and stderr).
void expectRefused(std::string const& args, std::string const& expected) {
  CliRun const r = run(args, true);
  EXPECT_NE(r.code, 0) << args;
  EXPECT_NE(r.out.find(expected), std::string::npos) << args << "\n" << r.out;
}

std::string readAll(fs::path const& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void writeAll(fs::path const& p, std::string const& data) {
  std::ofstream f(p, std::ios::binary);
  f.write(data.data(), static_cast<std::streamsize>(data.size()));
}

fs::path tempDir(std::string const& name) {
  fs::path d = fs::temp_directory_path() / ("sigparam_e2e_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string data(std::string const& name) { return std::string(SIGPARAM_TEST_DATA_DIR) + "/" + name; }

// n×n-vertex grid over the unit square in the z = 0 plane.
Mesh grid(int n) {
  Mesh m;
  m.V.resize(n * n, 3);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) m.V.row(j * n + i) << double(i) / (n - 1), double(j) / (n - 1), 0;
  m.F.resize(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

// The issue's analytic case: the unit square with UV = xy; signal _SIGNAL = A x² + B y² on a
// 200×200-vertex grid. Linear-metric energy (Σ R_f)(Σ areaUV)² with R = welsum(h hᵀ)/4,
// h = [2A, 0, 2B]: welsum = 4A²/5 + 8AB/9 + 4B²/5, so E = A²/5 + 2AB/9 + B²/5 (area 1).
TEST(CliAnalyze, UnitSquareLinearEnergyMatchesClosedForm) {
  fs::path dir = tempDir("analyze");
  double const A = 0.8, B = 0.2;
  Mesh square = grid(2);
  square.UV = square.V.leftCols(2);
  Result<std::string> sq = writeGlb(square);
  ASSERT_TRUE(sq.isOk()) << sq.status().toString();
  writeAll(dir / "square.glb", *sq);
  Mesh high = grid(200);
  Eigen::MatrixXd s(high.numVertices(), 1);
  for (int v = 0; v < high.numVertices(); ++v) {
    s(v, 0) = A * high.V(v, 0) * high.V(v, 0) + B * high.V(v, 1) * high.V(v, 1);
  }
  high.attributes["_SIGNAL"] = s;
  Result<std::string> hi = writeGlb(high);
  ASSERT_TRUE(hi.isOk()) << hi.status().toString();
  writeAll(dir / "grid.glb", *hi);

  CliRun r = run("analyze " + (dir / "square.glb").string() + " --signal " + (dir / "grid.glb").string() +
              " --signal-kind attribute:_SIGNAL --json");
  ASSERT_EQ(r.code, 0) << r.out;
  nlohmann::json j = nlohmann::json::parse(r.out);
  double const expected = A * A / 5 + 2 * A * B / 9 + B * B / 5;
  double const linear = j["total"]["energy"]["linear"].get<double>();
  EXPECT_NEAR(linear, expected, 0.03 * expected) << r.out;
  EXPECT_EQ(j["total"]["faces"].get<int>(), 2);
  EXPECT_EQ(j["charts"].size(), 1u);
  EXPECT_TRUE(j["total"]["predicted_sae"].contains("64"));
  EXPECT_TRUE(j["total"]["predicted_sae"].contains("4096"));
  // Predicted SAE falls 4× per doubling (δ² scaling).
  double p64 = j["total"]["predicted_sae"]["64"].get<double>();
  double p128 = j["total"]["predicted_sae"]["128"].get<double>();
  EXPECT_NEAR(p64 / p128, 4.0, 1e-9);
  EXPECT_GT(j["total"]["energy"]["constant"].get<double>(), 0);
  EXPECT_GT(j["total"]["energy"]["stretch"].get<double>(), 0);
  fs::remove_all(dir);
}

// analyze of a baked atlas prints the same bytes on one thread and on two.
TEST(CliAnalyze, TheSameOutputOnOneAndTwoThreads) {
  fs::path dir = tempDir("analyze-threads");
  ASSERT_EQ(run("bake " + data("nefertiti-low.glb") + " --signal " + data("nefertiti-high.glb") +
                " --size 128 --no-preview -q -o " + dir.string()).code, 0);
  std::string outs[2];
  for (int i = 0; i < 2; ++i) {
    CliRun const r = run("analyze " + (dir / "result.glb").string() + " --signal " + data("nefertiti-high.glb") +
                         " --json --threads " + std::to_string(i + 1));
    ASSERT_EQ(r.code, 0) << r.out;
    outs[i] = r.out;
  }
  EXPECT_GT(nlohmann::json::parse(outs[0])["charts"].size(), 1u);
  EXPECT_EQ(outs[0], outs[1]);
  fs::remove_all(dir);
}

TEST(CliAnalyze, MeshWithoutUvIsAClearError) {
  CliRun r = run("analyze " + data("nefertiti-low.glb") + " --json");
  EXPECT_NE(r.code, 0);
}

// A whole local bake of a real disk model, its outputs checked independently.
TEST(CliBake, MushroomOutputsAreValidAndEvalAgrees) {
  fs::path dir = tempDir("bake");
  CliRun r = run("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
              " --size 128 -q -o " + (dir / "out").string());
  ASSERT_EQ(r.code, 0);
  nlohmann::json rep = nlohmann::json::parse(readAll(dir / "out" / "report.json"));
  EXPECT_EQ(rep["metric"], "linear");
  EXPECT_EQ(rep["size"][0].get<int>(), 128);
  EXPECT_EQ(rep["stretch_fraction"].get<double>(), defaultStretchFraction(ParamMetric::kLinear));
  for (char const* k : {"charts", "energy", "utilization", "seconds"}) EXPECT_TRUE(rep.contains(k)) << k;
  EXPECT_TRUE(rep["seconds"].contains("total"));
  double const measured = rep["sae"]["measured"].get<double>();
  EXPECT_GT(measured, 0);
  EXPECT_LT(measured, 0.5);

  Result<LoadedMesh> res = loadMeshFile((dir / "out" / "result.glb").string());
  ASSERT_TRUE(res.isOk()) << res.status().toString();
  AtlasCheck check = checkAtlas(res->mesh, 128, 128);
  EXPECT_TRUE(check.valid());
  EXPECT_EQ(check.flipped_triangles, 0);
  EXPECT_EQ(check.overlapping_texels, 0);
  EXPECT_EQ(check.out_of_range_uvs, 0);
  EXPECT_EQ(res->mesh.numFaces(), 934);

  CliRun e = run("eval " + (dir / "out" / "result.glb").string() + " --signal " + data("mushroom-high.glb") +
              " --json");
  ASSERT_EQ(e.code, 0) << e.out;
  nlohmann::json ej = nlohmann::json::parse(e.out);
  // The same samples and texture; UVs went through float32 in the GLB, which moves the samples'
  // texture positions by ~1e-8: where the tangent frame turns fast inside a texel (the sliver at
  // the input's vertex 495, whose NORMAL is 17° off its neighbours') that shows at ~2e-6.
  EXPECT_NEAR(ej["sae_rms"].get<double>(), measured, 1e-5 * measured);
  EXPECT_EQ(ej["samples"].get<int>(), 200000);
  EXPECT_TRUE(ej.contains("sae_max"));
  fs::remove_all(dir);
}

// --max-distance: the shot bound is recorded in result.glb, and eval against the same source shoots
// with it (an eval at the default 5 % would measure against another truth); a mismatched pair warns
// on stderr, a matched one does not.
TEST(CliBake, MaxDistanceIsRecordedForEvalAndAMismatchedPairWarns) {
  fs::path dir = tempDir("pairing");
  std::string const out = (dir / "tight").string();
  CliRun r = run("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                     " --size 64 --texels point --no-preview --max-distance 0.0005 -q -o " + out, true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("sigparam: warning: signal: "), std::string::npos) << "most shots miss 0.0005: " << r.out;
  nlohmann::json const rep = nlohmann::json::parse(readAll(fs::path(out) / "report.json"));
  double const measured = rep["sae"]["measured"].get<double>();
  std::string const eval = "eval " + out + "/result.glb --signal " + data("mushroom-high.glb") + " --json";
  CliRun e = run(eval);
  ASSERT_EQ(e.code, 0) << e.out;
  EXPECT_NEAR(nlohmann::json::parse(e.out)["sae_rms"].get<double>(), measured, 1e-5 * measured);
  CliRun wide = run(eval + " --max-distance 1");
  ASSERT_EQ(wide.code, 0) << wide.out;
  EXPECT_GT(std::abs(nlohmann::json::parse(wide.out)["sae_rms"].get<double>() - measured), 1e-3 * measured)
      << "another bound, another truth";

  CliRun matched = run("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                           " --size 64 --no-preview -q -o " + (dir / "matched").string(), true);
  ASSERT_EQ(matched.code, 0) << matched.out;
  EXPECT_EQ(matched.out.find("warning"), std::string::npos) << matched.out;
  CliRun mismatched = run("bake " + data("mushroom-low.glb") + " --signal " + data("fandisk-high.glb") +
                              " --size 64 --no-preview -q -o " + (dir / "mismatched").string(), true);
  ASSERT_EQ(mismatched.code, 0) << mismatched.out;
  EXPECT_NE(mismatched.out.find("found no surface of the signal mesh within the shot bound"), std::string::npos)
      << mismatched.out;
  CliRun bad = run("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                       " --max-distance 5x -o " + (dir / "bad").string(), true);
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("max_distance"), std::string::npos) << bad.out;
  fs::remove_all(dir);
}

// The report of a bake without its measured durations.
nlohmann::json reportWithoutSeconds(fs::path const& out_dir) {
  nlohmann::json rep = nlohmann::json::parse(readAll(out_dir / "report.json"));
  rep.erase("seconds");
  return rep;
}

// FNV-1a 64 of some bytes: a fixed expectation for a file's bytes.
uint64_t fnv1a(std::string const& bytes) {
  uint64_t h = 14695981039346656037ull;
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
  return h;
}

// The JSON chunk of a GLB file.
nlohmann::json glbJson(fs::path const& file) {
  nlohmann::json doc;
  std::string bin;
  testing::splitGlb(readAll(file), doc, bin);
  return doc;
}

// The default output renders (docs/FORMAT.md §7.1): NORMAL and TANGENT on every primitive, a
// tangent-space map as the material's normalTexture, embedded in result.glb (the same bytes as
// texture.png); eval reads the embedded image and decodes it to object space to the bake's SAE.
TEST(CliBake, TangentSpaceNormalMapEmbeddedAsTheNormalTextureByDefault) {
  fs::path dir = tempDir("tangent");
  ASSERT_EQ(run("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                " --size 128 -q -o " + dir.string())
                .code,
            0);
  nlohmann::json const doc = glbJson(dir / "result.glb");
  nlohmann::json const& sig = doc["asset"]["extras"]["signal"];
  EXPECT_EQ(sig["normal_space"], "tangent");
  EXPECT_EQ(sig["image"], 0);
  EXPECT_EQ(sig["texture"], "texture.png");
  ASSERT_EQ(doc["materials"].size(), 1u);
  EXPECT_EQ(doc["materials"][0]["normalTexture"]["index"], 0);
  EXPECT_EQ(doc["materials"][0]["normalTexture"]["scale"], 1.0);
  EXPECT_EQ(doc["textures"][0]["source"], 0);
  EXPECT_EQ(doc["images"][0]["mimeType"], "image/png");
  EXPECT_FALSE(doc["images"][0].contains("uri"));
  for (auto const& m : doc["meshes"])
    for (auto const& p : m["primitives"]) {
      EXPECT_EQ(p["material"], 0);
      EXPECT_EQ(doc["accessors"][p["attributes"]["TANGENT"].get<size_t>()]["type"], "VEC4");
      EXPECT_EQ(doc["accessors"][p["attributes"]["NORMAL"].get<size_t>()]["type"], "VEC3");
    }
  GltfLoadOptions lo;
  lo.load_images = true;
  Result<LoadedMesh> res = loadGltf(readAll(dir / "result.glb"), "result.glb", lo);
  ASSERT_TRUE(res.isOk()) << res.status().toString();
  ASSERT_EQ(res->images.size(), 1u);
  EXPECT_EQ(res->images[0].bytes, readAll(dir / "texture.png"));
  Eigen::MatrixXd const& t = res->mesh.attributes.at("TANGENT");
  Eigen::MatrixXd const& n = res->mesh.attributes.at("NORMAL");
  for (int v = 0; v < res->mesh.numVertices(); ++v) {
    EXPECT_NEAR(t.row(v).head<3>().norm(), 1, 1e-6) << v;
    EXPECT_NEAR(t.row(v).head<3>().dot(n.row(v)), 0, 1e-6) << v;
    EXPECT_EQ(std::abs(t(v, 3)), 1) << v;
  }

  double const measured = nlohmann::json::parse(readAll(dir / "report.json"))["sae"]["measured"].get<double>();
  // The embedded image, and the file (moved away so that only --texture can find it).
  fs::rename(dir / "texture.png", dir / "copy.png");
  for (std::string const extra : {std::string(), " --texture " + (dir / "copy.png").string()}) {
    CliRun e = run("eval " + (dir / "result.glb").string() + " --signal " + data("mushroom-high.glb") + extra +
                   " --json");
    ASSERT_EQ(e.code, 0) << e.out;
    // As in MushroomOutputsAreValidAndEvalAgrees: float32 UVs, a fast-turning frame.
    EXPECT_NEAR(nlohmann::json::parse(e.out)["sae_rms"].get<double>(), measured, 1e-5 * measured) << extra;
  }
  // Decoded with the MikkTSpace reference's per-pixel frame instead of the one baked against: a
  // different number, of the same order (docs/RESULTS.md "Tangent-space normal maps").
  CliRun mikk = run("eval " + (dir / "result.glb").string() + " --signal " + data("mushroom-high.glb") +
                    " --frame mikktspace --json");
  ASSERT_EQ(mikk.code, 0) << mikk.out;
  double const other = nlohmann::json::parse(mikk.out)["sae_rms"].get<double>();
  EXPECT_NE(other, measured);
  EXPECT_LT(other, 2 * measured);
  EXPECT_GT(other, 0.5 * measured);
  fs::remove_all(dir);
}

// --normal-space object keeps the object-space texture of the bakes before tangent-space maps
// (its bytes fixed here; last changed 2026-12-25 (later) by the least-squares texels' lattice
// quadrature, LsqTexelOptions::lattice: SAE 0.0051266 -> 0.0051338; before on 2026-12-25 by zlib
// level 5 instead of 6, the pixels unchanged; before on 2026-12-24 (late) by the PNG encoder's own zlib stream, the pixels unchanged, and before
// on 2026-12-24 by the bilinear gutter rule's packing, the gutter fill's preference for the
// triangle whose lookups read a texel and least-squares texels by default at 64²), with no material
// (glTF's normalTexture is tangent space) and "normal_space": "object"; --external-textures names
// texture.png by URI instead of embedding it.
TEST(CliBake, ObjectSpaceKeepsTheOldTextureAndExternalTexturesUseAUri) {
  fs::path dir = tempDir("object");
  std::string const args = "bake " + data("nefertiti-low.glb") + " --signal " + data("nefertiti-high.glb") +
                           " --size 64 -q ";
  ASSERT_EQ(run(args + "--normal-space object -o " + (dir / "object").string()).code, 0);
  ASSERT_EQ(run(args + "-o " + (dir / "tangent").string()).code, 0);
  ASSERT_EQ(run(args + "--external-textures -o " + (dir / "external").string()).code, 0);
  std::string const object_png = readAll(dir / "object" / "texture.png");
  EXPECT_EQ(fnv1a(object_png), 0xb39b193b404cb184ull) << std::hex << fnv1a(object_png);
  EXPECT_NE(object_png, readAll(dir / "tangent" / "texture.png"));
  nlohmann::json const object = glbJson(dir / "object" / "result.glb");
  EXPECT_FALSE(object.contains("materials"));
  EXPECT_FALSE(object.contains("images"));
  EXPECT_EQ(object["asset"]["extras"]["signal"]["normal_space"], "object");
  EXPECT_FALSE(object["asset"]["extras"]["signal"].contains("image"));

  EXPECT_EQ(readAll(dir / "external" / "texture.png"), readAll(dir / "tangent" / "texture.png"));
  nlohmann::json const external = glbJson(dir / "external" / "result.glb");
  EXPECT_EQ(external["images"], nlohmann::json::parse(R"([{"uri": "texture.png"}])"));
  EXPECT_EQ(external["materials"][0]["normalTexture"]["index"], 0);
  EXPECT_FALSE(external["asset"]["extras"]["signal"].contains("image"));
  for (char const* form : {"object", "tangent", "external"}) {
    double const measured = reportWithoutSeconds(dir / form)["sae"]["measured"].get<double>();
    CliRun e = run("eval " + (dir / form / "result.glb").string() + " --signal " + data("nefertiti-high.glb") +
                   " --json");
    ASSERT_EQ(e.code, 0) << form << ": " << e.out;
    EXPECT_NEAR(nlohmann::json::parse(e.out)["sae_rms"].get<double>(), measured, 1e-6 * measured) << form;
  }
  CliRun bad = run(args + "--normal-space world -o " + (dir / "bad").string(), true);
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("normal-space"), std::string::npos) << bad.out;
  fs::remove_all(dir);
}

// A colour signal's map is the material's baseColorTexture, which glTF reads as sRGB: the PNG holds
// sRGB-encoded values ("transfer": "srgb", docs/FORMAT.md §4), and eval decodes them back to the
// linear colours to the bake's SAE.
TEST(CliBake, ColourMapIsAnSrgbBaseColorTexture) {
  fs::path dir = tempDir("colour");
  Mesh m = grid(12);
  Eigen::MatrixXd color(m.numVertices(), 3);
  for (int v = 0; v < m.numVertices(); ++v) color.row(v) << m.V(v, 0), 0.2 + 0.6 * m.V(v, 1), 0.5;
  m.attributes["COLOR_0"] = color;
  Result<std::string> glb = writeGlb(m);
  ASSERT_TRUE(glb.isOk()) << glb.status().toString();
  writeAll(dir / "colour.glb", *glb);
  // Point texels: each stores the sample itself (least squares may round a texel to the level on
  // the other side of 187.5 to lower the integrated error).
  ASSERT_EQ(run("bake " + (dir / "colour.glb").string() + " --signal-kind color --size 64 --texels point -q -o " +
                (dir / "out").string())
                .code,
            0);
  nlohmann::json const doc = glbJson(dir / "out" / "result.glb");
  EXPECT_EQ(doc["asset"]["extras"]["signal"]["transfer"], "srgb");
  EXPECT_FALSE(doc["asset"]["extras"]["signal"].contains("normal_space"));
  EXPECT_EQ(doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"], 0);
  EXPECT_FALSE(doc["materials"][0].contains("normalTexture"));
  EXPECT_EQ(doc["images"][0]["mimeType"], "image/png");
  // Blue is 0.5 everywhere: sRGB 0.7354, stored 188 (linear would be 128).
  Result<Image> png = decodePng(readAll(dir / "out" / "texture.png"));
  ASSERT_TRUE(png.isOk());
  for (size_t i = 2; i < png->data.size(); i += size_t(png->channels))
    ASSERT_EQ(std::lround(png->data[i] * 255), 188) << "texel " << i / size_t(png->channels);
  double const measured = reportWithoutSeconds(dir / "out")["sae"]["measured"].get<double>();
  EXPECT_LT(measured, 2.0 / 255);
  // glTF multiplies the base colour by COLOR_0: the result keeps the colours as _COLOR_0, which
  // eval compares with.
  nlohmann::json const& attributes = doc["meshes"][0]["primitives"][0]["attributes"];
  EXPECT_FALSE(attributes.contains("COLOR_0")) << attributes.dump();
  EXPECT_TRUE(attributes.contains("_COLOR_0")) << attributes.dump();
  CliRun e = run("eval " + (dir / "out" / "result.glb").string() + " --json");
  ASSERT_EQ(e.code, 0) << e.out;
  EXPECT_NEAR(nlohmann::json::parse(e.out)["sae_rms"].get<double>(), measured, 1e-6 * measured);
  fs::remove_all(dir);
}

// The Khronos validator's verdict on a file (scripts/validate-gltf.js): exit 0 = no error or warning.
CliRun validate(fs::path const& file) {
  return runCommand("node '" + std::string(SIGPARAM_SOURCE_DIR) + "/scripts/validate-gltf.js' '" + file.string() + "' 2>&1");
}

// --material-slot: an attribute of three channels as glTF's packed occlusion / roughness / metallic
// texture, a colour as the emissive texture (sRGB, like the base colour); wrong pairs are refused.
TEST(CliBake, MaterialSlotsPutTheMapWhereGltfReadsIt) {
  fs::path dir = tempDir("slots");
  Mesh m = grid(12);
  Eigen::MatrixXd orm(m.numVertices(), 3), color(m.numVertices(), 3);
  for (int v = 0; v < m.numVertices(); ++v) {
    orm.row(v) << 0.5 + 0.4 * m.V(v, 0), 0.2 + 0.6 * m.V(v, 1), 0.6;
    color.row(v) << m.V(v, 0), 0.5, 0.25;
  }
  m.attributes["_ORM"] = orm;
  m.attributes["COLOR_0"] = color;
  Result<std::string> glb = writeGlb(m);
  ASSERT_TRUE(glb.isOk());
  writeAll(dir / "in.glb", *glb);
  std::string const in = (dir / "in.glb").string() + " --size 64 -q";
  ASSERT_EQ(run("bake " + in + " --signal-kind attribute:_ORM --material-slot orm -o " + (dir / "orm").string()).code, 0);
  nlohmann::json doc = glbJson(dir / "orm" / "result.glb");
  nlohmann::json const& mat = doc["materials"][0];
  EXPECT_EQ(mat["occlusionTexture"]["index"], 0) << mat.dump();
  EXPECT_EQ(mat["pbrMetallicRoughness"]["metallicRoughnessTexture"]["index"], 0) << mat.dump();
  EXPECT_EQ(mat["pbrMetallicRoughness"]["metallicFactor"], 1.0);
  EXPECT_FALSE(doc["asset"]["extras"]["signal"].contains("transfer")) << "occlusion/roughness/metallic are linear";
  Result<Image> png = decodePng(readAll(dir / "orm" / "texture.png"));
  ASSERT_TRUE(png.isOk());
  for (size_t i = 2; i < png->data.size(); i += size_t(png->channels))  // metallic 0.6, stored linear
    ASSERT_EQ(std::lround(png->data[i] * 255), 153) << "texel " << i / size_t(png->channels);
  CliRun v = validate(dir / "orm" / "result.glb");
  EXPECT_EQ(v.code, 0) << v.out;

  ASSERT_EQ(run("bake " + in + " --signal-kind color --material-slot emissive -o " + (dir / "emissive").string()).code, 0);
  doc = glbJson(dir / "emissive" / "result.glb");
  EXPECT_EQ(doc["materials"][0]["emissiveTexture"]["index"], 0) << doc["materials"][0].dump();
  EXPECT_EQ(doc["materials"][0]["emissiveFactor"], nlohmann::json::parse("[1.0, 1.0, 1.0]"));
  EXPECT_EQ(doc["asset"]["extras"]["signal"]["transfer"], "srgb");
  EXPECT_TRUE(doc["meshes"][0]["primitives"][0]["attributes"].contains("COLOR_0")) << "not multiplied into emission";
  v = validate(dir / "emissive" / "result.glb");
  EXPECT_EQ(v.code, 0) << v.out;
  CliRun e = run("eval " + (dir / "emissive" / "result.glb").string() + " --json");
  ASSERT_EQ(e.code, 0) << e.out;
  EXPECT_LT(nlohmann::json::parse(e.out)["sae_rms"].get<double>(), 2.0 / 255);

  for (std::string const& bad : {std::string(" --signal-kind attribute:_ORM --material-slot normal"),
                                 std::string(" --signal-kind color --material-slot orm"),
                                 std::string(" --material-slot base-color"),
                                 std::string(" --normal-space object --material-slot normal")}) {
    CliRun r = run("bake " + in + bad + " -o " + (dir / "bad").string(), true);
    EXPECT_NE(r.code, 0) << bad;
    EXPECT_NE(r.out.find("material_slot"), std::string::npos) << bad << ": " << r.out;
  }
  fs::remove_all(dir);
}

TEST(CliBake, DeterministicWhateverTheThreadCount) {
  fs::path dir = tempDir("det");
  for (int t : {1, 2}) {
    CliRun r = run("bake " + data("nefertiti-low.glb") + " --signal " + data("nefertiti-high.glb") +
                " --size 64 -q --threads " + std::to_string(t) + " -o " + (dir / std::to_string(t)).string());
    ASSERT_EQ(r.code, 0);
  }
  EXPECT_EQ(readAll(dir / "1" / "texture.png"), readAll(dir / "2" / "texture.png"));
  EXPECT_EQ(readAll(dir / "1" / "result.glb"), readAll(dir / "2" / "result.glb"));
  EXPECT_EQ(readAll(dir / "1" / "preview.png"), readAll(dir / "2" / "preview.png"));
  EXPECT_FALSE(readAll(dir / "1" / "preview.png").empty());
  fs::remove_all(dir);
}

// --target-sae: the smallest power-of-two size predicted within 30 % of the target, then one size up
// at a time while the measurement misses it (up to --max-size).
TEST(CliBake, TargetSaePicksAPowerOfTwoAndReportsIt) {
  fs::path dir = tempDir("target");
  CliRun r = run("bake " + data("nefertiti-low.glb") + " --signal " + data("nefertiti-high.glb") +
                 " --target-sae 0.02 --bits 16 -q -o " + dir.string());
  ASSERT_EQ(r.code, 0);
  nlohmann::json rep = nlohmann::json::parse(readAll(dir / "report.json"));
  int const size = rep["size"][0].get<int>();
  EXPECT_EQ(size & (size - 1), 0) << size;
  EXPECT_GE(size, 64);
  EXPECT_DOUBLE_EQ(rep["sae"]["target"].get<double>(), 0.02);
  EXPECT_LE(rep["sae"]["measured"].get<double>(), 0.02);
  // A smaller target never gives a smaller texture, and is met too. On mushroom's 8-bit normals the
  // prediction (fitted at 256-1024) is 2.6x below the measurement at 128 (docs/RESULTS.md, "A
  // prediction to trust"), so the first size misses and the bake steps up.
  CliRun r2 = run("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                  " --target-sae 0.005 -q -o " + (dir / "fine").string());
  ASSERT_EQ(r2.code, 0);
  nlohmann::json rep2 = nlohmann::json::parse(readAll(dir / "fine" / "report.json"));
  CliRun r3 = run("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                  " --target-sae 0.02 -q -o " + (dir / "coarse").string());
  ASSERT_EQ(r3.code, 0);
  nlohmann::json rep3 = nlohmann::json::parse(readAll(dir / "coarse" / "report.json"));
  EXPECT_GE(rep2["size"][0].get<int>(), rep3["size"][0].get<int>());
  EXPECT_LE(rep3["sae"]["measured"].get<double>(), 0.02);
  EXPECT_LE(rep2["sae"]["measured"].get<double>(), 0.005);
  EXPECT_TRUE(rep2["warnings"].empty()) << rep2["warnings"].dump();
  // The predicted size missed and the bake stepped up, doubling.
  std::vector<int> const tried = rep2["sae"]["baked_sizes"].get<std::vector<int>>();
  ASSERT_GE(tried.size(), 2u) << rep2["sae"].dump();
  for (size_t i = 1; i < tried.size(); ++i) EXPECT_EQ(tried[i], 2 * tried[i - 1]);
  EXPECT_EQ(tried.back(), rep2["size"][0].get<int>());
  fs::remove_all(dir);
}

// --max-faces: a target over the limit is refused by name; at the limit it bakes.
TEST(CliBake, MaxFacesRefusesLargerMeshes) {
  fs::path dir = tempDir("max-faces");
  expectRefused("bake " + data("mushroom-low.glb") + " --size 64 --max-faces 900 -q -o " + dir.string(), "max_faces");
  CliRun at = run("bake " + data("mushroom-low.glb") + " --size 64 --max-faces 934 --no-preview -q -o " + dir.string());
  EXPECT_EQ(at.code, 0) << at.out;
  fs::remove_all(dir);
}

// --chart-count budget from the command line: report.json lists the chart counts tried; an unknown
// value and --target-sae are refused.
TEST(CliBake, ChartCountBudgetFromTheCommandLine) {
  fs::path dir = tempDir("chart-budget");
  CliRun r = run("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                 " --size 64 --chart-count budget --no-preview -q -o " + dir.string());
  ASSERT_EQ(r.code, 0) << r.out;
  nlohmann::json rep = nlohmann::json::parse(readAll(dir / "report.json"));
  ASSERT_TRUE(rep.contains("chart_budget"));
  EXPECT_GE(rep["chart_budget"].size(), 2u);
  EXPECT_LT(rep["charts"].get<int>(), rep["chart_budget"][0]["charts"].get<int>());
  expectRefused("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                    " --size 64 --chart-count some -q -o " + (dir / "x").string(),
                "chart-count");
  expectRefused("bake " + data("mushroom-low.glb") + " --target-sae 0.01 --chart-count budget -q -o " +
                    (dir / "y").string(),
                "chart_count");
  fs::remove_all(dir);
}

// A target that cannot be met within --max-size: the largest allowed size, and a warning saying the
// measurement misses the target (the bake still succeeds).
// Bakes nefertiti with `options` into a fresh directory `name` and returns its report.json.
nlohmann::json bakeNefertitiReport(std::string const& name, std::string const& options) {
  fs::path dir = tempDir(name);
  CliRun r = run("bake " + data("nefertiti-low.glb") + " --signal " + data("nefertiti-high.glb") + " " +
                 options + " -q -o " + dir.string());
  EXPECT_EQ(r.code, 0) << r.out;
  nlohmann::json rep = nlohmann::json::parse(readAll(dir / "report.json"));
  fs::remove_all(dir);
  return rep;
}

TEST(CliBake, TargetSaeBeyondMaxSizeWarns) {
  nlohmann::json rep = bakeNefertitiReport("target-max", "--target-sae 0.0001 --max-size 128 --bits 16");
  EXPECT_EQ(rep["size"][0].get<int>(), 128);
  EXPECT_GT(rep["sae"]["measured"].get<double>(), 0.0001);
  EXPECT_NE(rep["warnings"].dump().find("misses the target"), std::string::npos)
      << rep["warnings"].dump();
}

// eval --breakdown --json: 8 bands (interior, then border; the last of each open-ended) whose areas
// and error shares sum to 1, and the worst-sample shares, growing with the fraction; the same output
// whatever --threads, which refuses a negative count.
TEST(CliEval, BreakdownJson) {
  fs::path dir = tempDir("breakdown");
  ASSERT_EQ(run("bake " + data("nefertiti-low.glb") + " --signal " + data("nefertiti-high.glb") +
                " --size 128 --bits 16 -q -o " + dir.string()).code, 0);
  CliRun r = run("eval " + (dir / "result.glb").string() + " --signal " + data("nefertiti-high.glb") +
                 " --breakdown --json");
  ASSERT_EQ(r.code, 0) << r.out;
  nlohmann::json ev = nlohmann::json::parse(r.out);
  ASSERT_EQ(ev["breakdown"].size(), 8u);
  double area = 0, share = 0;
  for (size_t i = 0; i < 8; ++i) {
    nlohmann::json const& b = ev["breakdown"][i];
    EXPECT_EQ(b["edge"].get<std::string>(), i < 4 ? "interior" : "border");
    EXPECT_EQ(b["to"].is_null(), i % 4 == 3);
    area += b["area_fraction"].get<double>();
    share += b["error_share"].get<double>();
  }
  EXPECT_NEAR(area, 1.0, 1e-9);
  EXPECT_NEAR(share, 1.0, 1e-9);
  ASSERT_EQ(ev["worst_samples"].size(), 3u);
  EXPECT_LT(ev["worst_samples"][0]["error_share"].get<double>(),
            ev["worst_samples"][2]["error_share"].get<double>());
  // The same measurement on one thread and on two (the default is every core) prints the same bytes.
  for (char const* threads : {"1", "2"}) {
    CliRun const t = run("eval " + (dir / "result.glb").string() + " --signal " + data("nefertiti-high.glb") +
                         " --breakdown --json --threads " + threads);
    ASSERT_EQ(t.code, 0) << t.out;
    EXPECT_EQ(t.out, r.out) << "--threads " << threads;
  }
  EXPECT_NE(run("eval " + (dir / "result.glb").string() + " --threads -1").code, 0);
  fs::remove_all(dir);
}

// eval --per-face: a CSV with a header and one row per face; the measured column sums to
// rms² · area (the Monte-Carlo estimate of ∫ error² dA), the predicted columns are non-negative.
TEST(CliEval, PerFaceCsv) {
  fs::path dir = tempDir("per-face");
  ASSERT_EQ(run("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                " --size 128 --bits 16 -q -o " + dir.string()).code, 0);
  fs::path const csv = dir / "faces.csv";
  CliRun r = run("eval " + (dir / "result.glb").string() + " --signal " + data("mushroom-high.glb") +
                 " --per-face " + csv.string() + " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  nlohmann::json ev = nlohmann::json::parse(r.out);
  std::ifstream in(csv);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "face,area,texel_area,anisotropy,border_edges,samples,measured,taylor,kink");
  int rows = 0;
  long long samples = 0;
  double area = 0, measured = 0, kink = 0;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::vector<double> v;
    for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
    ASSERT_EQ(v.size(), 9u) << line;
    EXPECT_EQ(v[0], rows);
    area += v[1];
    samples += static_cast<long long>(v[5]);
    measured += v[6];
    EXPECT_GE(v[7], 0.0);
    EXPECT_GE(v[8], 0.0);
    kink += v[8];
    ++rows;
  }
  std::ifstream rep_in(dir / "report.json");
  nlohmann::json const rep = nlohmann::json::parse(rep_in);
  EXPECT_EQ(rows, rep["faces"].get<int>());
  EXPECT_EQ(samples, ev["samples"].get<long long>());
  double const rms = ev["sae_rms"].get<double>();
  EXPECT_NEAR(measured, rms * rms * area, 1e-6 * rms * rms * area);
  EXPECT_GT(kink, 0.0);
  // A path that cannot be written fails with a message.
  CliRun bad = run("eval " + (dir / "result.glb").string() + " --signal " + data("mushroom-high.glb") +
                   " --per-face " + (dir / "no/such/dir/faces.csv").string(), true);
  EXPECT_NE(bad.code, 0);
  fs::remove_all(dir);
}

// 8-bit quantization bounds the SAE from below (on nefertiti's normals about 0.0026 at 512): a
// target under it steps up more than once, then stops once a doubling no longer pays, with a
// warning, instead of baking up to max_size.
TEST(CliBake, TargetSaeStopsWhenDoublingNoLongerPays) {
  nlohmann::json rep = bakeNefertitiReport("target-floor", "--target-sae 0.0015 --bits 8");
  EXPECT_LT(rep["size"][0].get<int>(), 8192);
  EXPECT_GT(rep["sae"]["measured"].get<double>(), 0.0015);
  std::vector<int> const tried = rep["sae"]["baked_sizes"].get<std::vector<int>>();
  EXPECT_GE(tried.size(), 3u) << rep["sae"].dump();
  EXPECT_EQ(tried.back(), rep["size"][0].get<int>());
  EXPECT_NE(rep["warnings"].dump().find("lowered the measured SAE by less than 1.3x"), std::string::npos)
      << rep["warnings"].dump();
  // The prediction nears its floor (8-bit rounding) before the target: the size search hands the
  // bake its last size that still gained.
  EXPECT_NE(rep["warnings"].dump().find("is predicted to lower the SAE by less than 1.3x; the bake starts at"),
            std::string::npos)
      << rep["warnings"].dump();
}

// A glTF scene with a node hierarchy (gltf_test_util.h: parent TRS, children with a matrix and TRS,
// a mesh instanced twice, one mirrored, a mesh of two primitives): result.glb keeps it.
TEST(CliBake, GltfNodeHierarchyIsKeptInTheResult) {
  fs::path dir = tempDir("hierarchy");
  std::string const input = testing::hierarchyGlb();
  writeAll(dir / "scene.glb", input);
  for (int t : {1, 2}) {
    CliRun r = run("bake " + (dir / "scene.glb").string() + " --size 128 -q --threads " +
                   std::to_string(t) + " -o " + (dir / std::to_string(t)).string());
    ASSERT_EQ(r.code, 0);
  }
  std::string const result = readAll(dir / "1" / "result.glb");
  EXPECT_EQ(result, readAll(dir / "2" / "result.glb"));
  nlohmann::json const rep = nlohmann::json::parse(readAll(dir / "1" / "report.json"));
  for (auto const& w : rep["warnings"]) EXPECT_EQ(w.get<std::string>().find("hierarchy"), std::string::npos) << w;

  nlohmann::json src, out;
  std::string bin;
  testing::splitGlb(input, src, bin);
  testing::splitGlb(result, out, bin);
  ASSERT_EQ(out["nodes"].size(), src["nodes"].size());
  for (size_t i = 0; i < src["nodes"].size(); ++i)
    for (char const* key : {"name", "matrix", "translation", "rotation", "scale", "children", "extras"})
      EXPECT_EQ(out["nodes"][i].value(key, nlohmann::json()), src["nodes"][i].value(key, nlohmann::json()))
          << "node " << i << " " << key;
  EXPECT_EQ(out["scenes"], src["scenes"]);
  EXPECT_EQ(out["scene"], src["scene"]);
  std::vector<std::string> mesh_names;
  for (int node : {1, 2, 3})
    mesh_names.push_back(out["meshes"][out["nodes"][node]["mesh"].get<size_t>()]["name"].get<std::string>());
  EXPECT_EQ(mesh_names, (std::vector<std::string>{"Pair", "Blob", "Blob.1"}));
  EXPECT_EQ(out["asset"]["extras"]["signal"]["kind"], "normal");

  // In world coordinates the result is the input's surface, face by face, with a valid atlas.
  Result<LoadedMesh> in = loadMeshFile((dir / "scene.glb").string());
  Result<LoadedMesh> res = loadMeshFile((dir / "1" / "result.glb").string());
  ASSERT_TRUE(in.isOk() && res.isOk());
  Mesh const& a = in->mesh;
  Mesh const& b = res->mesh;
  ASSERT_EQ(b.numFaces(), a.numFaces());
  ASSERT_TRUE(b.hasUV());
  double err = 0;
  for (int f = 0; f < a.numFaces(); ++f)
    for (int k = 0; k < 3; ++k) err = std::max(err, (a.V.row(a.F(f, k)) - b.V.row(b.F(f, k))).norm());
  EXPECT_LT(err, 1e-5);
  ASSERT_EQ(res->primitives.size(), in->primitives.size());
  EXPECT_EQ(b.face_primitive, a.face_primitive);
  AtlasCheck const check = checkAtlas(b, 128, 128);
  EXPECT_TRUE(check.valid());
  fs::remove_all(dir);
}

// --tune-stretch-fraction bakes with every candidate λ, keeps the lowest measured try, and its
// outputs are those of a plain bake with that λ (byte for byte: the choice changes nothing else).
// The constant metric on mushroom at 128 is a bake where the default λ (0.05) is not the best
// (docs/RESULTS.md, Stretch fraction), so keeping the default would fail here.
TEST(CliBake, TuneStretchFractionKeepsTheLowestTry) {
  fs::path dir = tempDir("tune");
  std::string const base = "bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                           " --metric constant --size 128 --bits 16 -q -o ";
  ASSERT_EQ(run(base + (dir / "tuned").string() + " --tune-stretch-fraction").code, 0);
  nlohmann::json rep = nlohmann::json::parse(readAll(dir / "tuned" / "report.json"));
  auto const& tries = rep["stretch_fraction_tuning"]["tries"];
  ASSERT_EQ(tries.size(), std::size(kTuneStretchFractions));
  EXPECT_EQ(rep["stretch_fraction_tuning"]["samples"].get<int64_t>(), kTuneSamples);
  double best = 1e300, best_lambda = -1, worst = 0;
  for (size_t i = 0; i < tries.size(); ++i) {
    EXPECT_EQ(tries[i]["stretch_fraction"].get<double>(), kTuneStretchFractions[i]);
    ASSERT_TRUE(tries[i]["sae"].is_number()) << tries[i].dump();
    double const e = tries[i]["sae"].get<double>();
    EXPECT_GT(e, 0);
    worst = std::max(worst, e);
    if (e < best) best = e, best_lambda = kTuneStretchFractions[i];
  }
  EXPECT_LT(best, worst);  // λ matters on this model
  EXPECT_EQ(rep["stretch_fraction"].get<double>(), best_lambda);
  EXPECT_NE(best_lambda, defaultStretchFraction(ParamMetric::kConstant)) << "tuning kept the default";
  EXPECT_TRUE(rep["seconds"].contains("tune"));
  // The reported SAE is measured on other points than the tries: the same atlas and texture, so
  // equal values would mean equal points.
  EXPECT_EQ(rep["sae"]["samples"].get<int64_t>(), 200000);
  EXPECT_NE(rep["sae"]["measured"].get<double>(), best);
  std::ostringstream lambda;
  lambda << best_lambda;
  ASSERT_EQ(run(base + (dir / "plain").string() + " --stretch-fraction " + lambda.str()).code, 0);
  EXPECT_EQ(readAll(dir / "tuned" / "texture.png"), readAll(dir / "plain" / "texture.png"));
  EXPECT_EQ(readAll(dir / "tuned" / "result.glb"), readAll(dir / "plain" / "result.glb"));
  nlohmann::json plain = nlohmann::json::parse(readAll(dir / "plain" / "report.json"));
  EXPECT_EQ(plain["sae"]["measured"], rep["sae"]["measured"]);
  // Not with an explicit λ, nor with the stretch metric.
  CliRun both = run(base + (dir / "x").string() + " --tune-stretch-fraction --stretch-fraction 0.1", true);
  EXPECT_NE(both.code, 0);
  EXPECT_NE(both.out.find("tune_stretch_fraction"), std::string::npos) << both.out;
  CliRun st = run("bake " + data("mushroom-low.glb") + " --metric stretch --tune-stretch-fraction -q -o " +
                      (dir / "y").string(),
                  true);
  EXPECT_NE(st.code, 0);
  EXPECT_NE(st.out.find("the stretch metric has no stretch fraction"), std::string::npos) << st.out;
  fs::remove_all(dir);
}

// With --target-sae the tuned bake steps up in size like an untuned one (mushroom's first size, 128,
// misses: see TargetSaePicksAPowerOfTwoAndReportsIt); each step bakes its own
// texture (the tuning's texture is reused only at the size it was made for): the stored texture has
// the final size and eval of the outputs gives the reported SAE.
TEST(CliBake, TuneWithTargetSaeBakesEachSteppedSizeAfresh) {
  fs::path dir = tempDir("tune-target");
  ASSERT_EQ(run("bake " + data("mushroom-low.glb") + " --signal " + data("mushroom-high.glb") +
                " --target-sae 0.002 --tune-stretch-fraction -q -o " + dir.string())
                .code,
            0);
  nlohmann::json rep = nlohmann::json::parse(readAll(dir / "report.json"));
  std::vector<int> const tried = rep["sae"]["baked_sizes"].get<std::vector<int>>();
  ASSERT_GE(tried.size(), 2u) << rep["sae"].dump();
  Result<Image> png = decodePng(readAll(dir / "texture.png"));
  ASSERT_TRUE(png.isOk()) << png.status().toString();
  EXPECT_EQ(png->width, tried.back());
  EXPECT_EQ(png->height, tried.back());
  CliRun e = run("eval " + (dir / "result.glb").string() + " --signal " + data("mushroom-high.glb") +
                 " --json");
  ASSERT_EQ(e.code, 0) << e.out;
  nlohmann::json ej = nlohmann::json::parse(e.out);
  double const measured = rep["sae"]["measured"].get<double>();
  // (eval rebuilds the tangent frames from result.glb's float NORMAL and TANGENT)
  EXPECT_NEAR(ej["sae_rms"].get<double>(), measured, 1e-5 * measured);
  fs::remove_all(dir);
}

// The scene of tests/assets bakes from a .gltf with its files, and to the same bytes as from its
// GLB, its data: URI form and the GLB `sigparam pack` makes of the .gltf (they hold the same numbers).
TEST(CliBake, GltfWithItsFilesBakesLikeItsSelfContainedForms) {
  fs::path dir = tempDir("gltf_files");
  CliRun p = run("pack " + testing::assetPath("scene.gltf") + " -o " + (dir / "packed.glb").string(), true);
  ASSERT_EQ(p.code, 0) << p.out;
  std::vector<std::string> const inputs = {testing::assetPath("scene.gltf"), testing::assetPath("scene.glb"),
                                           testing::assetPath("scene-embedded.gltf"), (dir / "packed.glb").string()};
  for (size_t i = 0; i < inputs.size(); ++i) {
    fs::path const out = dir / std::to_string(i);
    CliRun r = run("bake " + inputs[i] + " --size 128 -q -o " + out.string(), true);
    ASSERT_EQ(r.code, 0) << inputs[i] << ": " << r.out;
    Result<LoadedMesh> res = loadMeshFile((out / "result.glb").string());
    ASSERT_TRUE(res.isOk()) << res.status().toString();
    EXPECT_EQ(res->mesh.numFaces(), 2 * 934 + 562);
    EXPECT_TRUE(checkAtlas(res->mesh, 128, 128).valid()) << inputs[i];
    if (i == 0) continue;
    EXPECT_EQ(readAll(out / "result.glb"), readAll(dir / "0" / "result.glb")) << inputs[i];
    EXPECT_EQ(readAll(out / "texture.png"), readAll(dir / "0" / "texture.png")) << inputs[i];
    EXPECT_EQ(reportWithoutSeconds(out), reportWithoutSeconds(dir / "0")) << inputs[i];
  }
  fs::remove_all(dir);
}

// Every compressed and quantized form of the scene (tests/assets) bakes, as the target and as the
// signal mesh: a valid atlas over the same 2,430 triangles, and an SAE within 10 % of that of the
// uncompressed scene (1–2 % apart when measured: the codecs moved the surface and its normals by
// their quantization only).
TEST(CliBake, CompressedAndQuantizedFormsBake) {
  fs::path dir = tempDir("compressed");
  auto bake = [&](std::string const& file) {
    fs::path const out = dir / file;
    // In object space: a tangent-space map of a mesh's own normals stores (0, 0, 1), whose 8-bit
    // rounding (128/255) would dominate the SAE that this test compares between the codecs.
    CliRun r = run("bake " + testing::assetPath(file) + " --size 128 --normal-space object -q -o " + out.string(),
                   true);
    EXPECT_EQ(r.code, 0) << file << ": " << r.out;
    return out;
  };
  double const plain = reportWithoutSeconds(bake("scene.glb"))["sae"]["measured"].get<double>();
  for (char const* file : {"scene-draco.glb", "scene-meshopt.glb", "scene-meshopt-cc.glb", "scene-meshopt.gltf",
                           "scene-quantized.glb", "scene-quantized-vpn.glb"}) {
    fs::path const out = bake(file);
    Result<LoadedMesh> res = loadMeshFile((out / "result.glb").string());
    ASSERT_TRUE(res.isOk()) << file << ": " << res.status().toString();
    EXPECT_EQ(res->mesh.numFaces(), 2 * 934 + 562) << file;
    EXPECT_TRUE(checkAtlas(res->mesh, 128, 128).valid()) << file;
    double const sae = reportWithoutSeconds(out)["sae"]["measured"].get<double>();
    EXPECT_NEAR(sae, plain, 0.1 * plain) << file;
  }
  // As the signal mesh: the plain scene baked with the normals shot from a compressed form, whose
  // surface and normals moved by the codec's quantization only.
  for (char const* file : {"scene-draco.glb", "scene-meshopt-cc.glb"}) {
    fs::path const out = dir / (std::string("signal-") + file);
    CliRun r = run("bake " + testing::assetPath("scene.glb") + " --signal " + testing::assetPath(file) +
                       " --size 128 --normal-space object -q -o " + out.string(),
                   true);
    ASSERT_EQ(r.code, 0) << file << ": " << r.out;
    EXPECT_NEAR(reportWithoutSeconds(out)["sae"]["measured"].get<double>(), plain, 0.1 * plain) << file;
  }
  fs::remove_all(dir);
}

// A URI that leaves the file's folder: the bake and the pack refuse it, naming it (exit 1).
TEST(CliBake, GltfUriLeavingItsFolderIsRefused) {
  fs::path dir = tempDir("gltf_escape");
  fs::create_directories(dir / "model");
  fs::copy_file(testing::assetPath("scene.bin"), dir / "scene.bin");
  nlohmann::json doc = nlohmann::json::parse(readAll(testing::assetPath("scene.gltf")));
  doc["buffers"][0]["uri"] = "../scene.bin";
  doc["images"][0]["uri"] = (dir / "scene.bin").string();
  writeAll(dir / "model" / "scene.gltf", doc.dump());
  std::string const in = (dir / "model" / "scene.gltf").string();
  for (std::string const& cmd : {"bake " + in + " -q -o " + (dir / "out").string(),
                                 "pack " + in + " -o " + (dir / "packed.glb").string()}) {
    CliRun r = run(cmd, true);
    EXPECT_EQ(r.code, 1) << cmd;
    EXPECT_NE(r.out.find("buffer 0: URI '../scene.bin' refused: a '..' segment leaves the folder"),
              std::string::npos)
        << r.out;
  }
  EXPECT_FALSE(fs::exists(dir / "out" / "result.glb"));
  EXPECT_FALSE(fs::exists(dir / "packed.glb"));
  fs::remove_all(dir);
}

TEST(CliBake, BadOptionsAreRefused) {
  fs::path dir = tempDir("bad");
  EXPECT_NE(run("bake " + data("mushroom-low.glb") + " --bits 12 -q -o " + dir.string()).code, 0);
  EXPECT_NE(run("bake " + data("mushroom-low.glb") + " --metric cubic -q -o " + dir.string()).code, 0);
  EXPECT_NE(run("bake /nonexistent.glb -q -o " + dir.string()).code, 0);
  // λ = 0 lets flat-signal triangles collapse (the constant metric left 12 flipped triangles on
  // fandisk): refused with the field named.
  CliRun z = run("bake " + data("mushroom-low.glb") + " --stretch-fraction 0 -q -o " + dir.string(), true);
  EXPECT_NE(z.code, 0);
  EXPECT_NE(z.out.find("options.stretch_fraction"), std::string::npos) << z.out;
  fs::remove_all(dir);
}

// --maps normal,basecolor from a textured source (tests/assets mushroom-high-textured.glb): one
// texture per map, and `eval --map KIND` of result.glb measures each map as the bake did; the
// Khronos validator finds nothing to object to.
TEST(CliBake, SeveralMapsOneAtlasAndEvalMeasuresEachMap) {
  fs::path dir = tempDir("maps");
  std::string const source = testing::assetPath("mushroom-high-textured.glb");
  std::string const out = (dir / "out").string();
  CliRun r = run("bake " + data("mushroom-low.glb") + " --signal " + source +
                     " --maps normal,basecolor --size 128 --no-preview -q -o " + out, true);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(fs::path(out) / "texture-normal.png"));
  EXPECT_TRUE(fs::exists(fs::path(out) / "texture-basecolor.png"));
  nlohmann::json const rep = nlohmann::json::parse(readAll(fs::path(out) / "report.json"));
  ASSERT_EQ(rep["maps"].size(), 2u);
  for (int i = 0; i < 2; ++i) {
    std::string const kind = rep["maps"][i]["signal"];
    CliRun e = run("eval " + out + "/result.glb --signal " + source + " --map " + kind + " --json");
    ASSERT_EQ(e.code, 0) << e.out;
    nlohmann::json const ev = nlohmann::json::parse(e.out);
    EXPECT_EQ(ev["signal"], kind);
    double const baked = rep["maps"][i]["sae"]["measured"];
    EXPECT_NEAR(ev["sae_rms"].get<double>(), baked, 1e-4 * baked) << kind;
  }
  CliRun missing = run("eval " + out + "/result.glb --signal " + source + " --map orm", true);
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.out.find("the result has normal, basecolor"), std::string::npos) << missing.out;
  CliRun v = validate(fs::path(out) / "result.glb");
  EXPECT_EQ(v.code, 0) << v.out;
  fs::remove_all(dir);
}

// --atlas-per material on the two-material scene (tests/assets scene.gltf, its own base-colour
// texture as the signal): one texture per material, embedded or beside result.glb, and `eval` of
// the result, which finds each part's texture through its material's slot, measures what the bake
// measured; the Khronos validator finds nothing to object to.
TEST(CliBake, AtlasPerMaterialAndEvalFindsEachPartsTexture) {
  fs::path dir = tempDir("per-material");
  for (std::string const extra : {"", " --external-textures"}) {
    std::string const out = (dir / ("out" + std::to_string(extra.size()))).string();
    CliRun r = run("bake " + testing::assetPath("scene.gltf") + " --signal-kind basecolor --atlas-per material --size 128" +
                       extra + " --no-preview -q -o " + out,
                   true);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(fs::exists(fs::path(out) / "texture-material0.png"));
    EXPECT_TRUE(fs::exists(fs::path(out) / "texture-material1.png"));
    nlohmann::json const rep = nlohmann::json::parse(readAll(fs::path(out) / "report.json"));
    ASSERT_EQ(rep["atlases"].size(), 2u);
    double const measured = rep["sae"]["measured"];
    std::string const source = " --signal " + testing::assetPath("scene.gltf");
    CliRun e = run("eval " + out + "/result.glb" + source + " --json");
    ASSERT_EQ(e.code, 0) << e.out;
    nlohmann::json const ev = nlohmann::json::parse(e.out);
    EXPECT_EQ(ev["atlases"], 2);
    EXPECT_TRUE(ev["valid"].get<bool>());
    EXPECT_EQ(ev["charts"], rep["charts"]);
    EXPECT_NEAR(ev["sae_rms"].get<double>(), measured, 1e-5 * measured) << extra;
    CliRun v = validate(fs::path(out) / "result.glb");
    EXPECT_EQ(v.code, 0) << v.out;
    CliRun one = run("eval " + out + "/result.glb" + source + " --texture " + out + "/texture-material0.png", true);
    EXPECT_EQ(one.code, 2);
    EXPECT_NE(one.out.find("one atlas per material"), std::string::npos) << one.out;
    if (!extra.empty()) {  // a texture that is not there is named
      fs::remove(fs::path(out) / "texture-material1.png");
      CliRun missing = run("eval " + out + "/result.glb" + source, true);
      EXPECT_NE(missing.code, 0);
      EXPECT_NE(missing.out.find("texture-material1.png"), std::string::npos) << missing.out;
    }
  }
  fs::remove_all(dir);
}

// --signal-kind basecolor: the source's baseColorTexture (a known 16-bit image, clamped) shot onto
// the target and baked; eval of the result agrees with an SAE computed here from the image itself.
TEST(CliBake, BaseColorFromASourceTextureAndEvalAgreesWithAnIndependentSae) {
  fs::path dir = tempDir("basecolor");
  constexpr int kW = 16, kH = 8;
  auto stored = [](int i, int j, int k) { return std::round(65535.0 * ((i * 7 + j * 3 + k * 5) % 17) / 16.0) / 65535.0; };
  Image img(kW, kH, 3);
  for (int j = 0; j < kH; ++j)
    for (int i = 0; i < kW; ++i)
      for (int k = 0; k < 3; ++k) img.at(i, j, k) = stored(i, j, k);
  auto linear = [](double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); };
  // The truth at source UV (u, v): the image's bilinear lookup, clamped, of sRGB-decoded texels.
  auto truth = [&](double u, double v, int k) {
    double const x = u * kW - 0.5, y = v * kH - 0.5;
    int const i = int(std::floor(x)), j = int(std::floor(y));
    double const a = x - i, b = y - j;
    auto t = [&](int di, int dj) {
      return linear(stored(std::clamp(i + di, 0, kW - 1), std::clamp(j + dj, 0, kH - 1), k));
    };
    return (1 - b) * ((1 - a) * t(0, 0) + a * t(1, 0)) + b * ((1 - a) * t(0, 1) + a * t(1, 1));
  };
  Mesh source = grid(24);
  source.V.col(2).setConstant(0.005);
  source.UV = source.V.leftCols(2);
  GltfWriteOptions wo;
  wo.material = GltfWriteOptions::Material::kBaseColor;  // sampler: linear, clamp to edge
  wo.embedded_png = *encodePng(img, 16);
  writeAll(dir / "source.glb", *writeGlb(source, wo));
  writeAll(dir / "target.glb", *writeGlb(grid(6)));
  std::string const out = (dir / "out").string();
  CliRun r = run("bake " + (dir / "target.glb").string() + " --signal " + (dir / "source.glb").string() +
                     " --signal-kind basecolor --size 64 --bits 16 -q -o " + out, true);
  ASSERT_EQ(r.code, 0) << r.out;
  nlohmann::json const doc = glbJson(fs::path(out) / "result.glb");
  EXPECT_EQ(doc["asset"]["extras"]["signal"]["kind"], "basecolor");
  EXPECT_EQ(doc["asset"]["extras"]["signal"]["transfer"], "srgb");
  EXPECT_EQ(doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"], 0);
  CliRun e = run("eval " + out + "/result.glb --signal " + (dir / "source.glb").string() + " --json");
  ASSERT_EQ(e.code, 0) << e.out;
  double const evaluated = nlohmann::json::parse(e.out)["sae_rms"].get<double>();
  // The same SAE from first principles: eval's sample points on the result, the stored texture
  // (16-bit, sRGB) reconstructed bilinearly (clamp to edge), against the image above.
  Result<LoadedMesh> result = loadMeshFile(out + "/result.glb");
  ASSERT_TRUE(result.isOk());
  Result<Image> png = decodePng(readAll(fs::path(out) / "texture.png"));
  ASSERT_TRUE(png.isOk());
  Mesh const& m = result->mesh;
  double sum = 0;
  auto const points = samplePointsByArea(m, 200000, 1);
  for (SurfacePoint const& sp : points) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    Eigen::Vector2d uv = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) {
      p += sp.bary[k] * m.V.row(m.F(sp.face, k)).transpose();
      uv += sp.bary[k] * m.UV.row(m.F(sp.face, k)).transpose();
    }
    double const x = uv.x() * png->width - 0.5, y = uv.y() * png->height - 0.5;
    int const i = int(std::floor(x)), j = int(std::floor(y));
    double const a = x - i, b = y - j;
    double e2 = 0;
    for (int k = 0; k < 3; ++k) {
      auto t = [&](int di, int dj) {
        return png->at(std::clamp(i + di, 0, png->width - 1), std::clamp(j + dj, 0, png->height - 1), k);
      };
      double const c = (1 - b) * ((1 - a) * t(0, 0) + a * t(1, 0)) + b * ((1 - a) * t(0, 1) + a * t(1, 1));
      double const d = linear(c) - truth(p.x(), p.y(), k);
      e2 += d * d;
    }
    sum += e2;
  }
  double const independent = std::sqrt(sum / double(points.size()));
  std::printf("basecolor 64 16-bit: eval SAE %.7f, independent %.7f\n", evaluated, independent);
  EXPECT_NEAR(evaluated, independent, 1e-4 * independent);
  EXPECT_GT(independent, 0);
  // And the bake stored the image: reconstructing the 16×8 source at 64² (two charts' borders
  // cut through its texels) leaves 0.027; a texture of the right range but wrong content ~0.3.
  EXPECT_LT(independent, 0.04);
  CliRun v = validate(fs::path(out) / "result.glb");
  EXPECT_EQ(v.code, 0) << v.out;
  CliRun own = run("eval " + out + "/result.glb --signal-kind basecolor", true);
  EXPECT_NE(own.code, 0);
  EXPECT_NE(own.out.find("needs --signal"), std::string::npos) << own.out;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sigparam
