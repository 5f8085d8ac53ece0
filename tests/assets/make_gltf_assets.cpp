// Makes the glTF test assets (tests/assets/make-assets.sh runs it, then gltfpack) from bundled
// models: one scene of mushroom-low.glb and nefertiti-low.glb, written in several forms, and a
// coloured mushroom-high.glb.
//
// The scene: mesh 0 "Mushroom" (mushroom-low, material 0 "Cap") instanced by two nodes, mesh 1
// "Nefertiti" (nefertiti-low, material 1 "Stone") by one, all under a root node with a
// translation, rotation and scale. Every primitive has POSITION, NORMAL (the bundled ones),
// TEXCOORD_0 (a planar projection of x, y into [0.05, 0.95]²) and uint16 indices; both materials
// have a baseColorTexture, the 64×64 PNG scene.png (a procedural gradient with a checker).
//
// Written to OUT_DIR:
//   scene.gltf + scene.bin + scene.png   external buffer and image (the usual glTF on disk)
//   scene.glb                            the same, buffer in the BIN chunk, image in a buffer view
//   scene-embedded.gltf                  the same with data: URIs
//   scene-draco.glb                      every primitive KHR_draco_mesh_compression (draco's own
//                                        encoder: positions 14 bits, normals 10, texcoords 12)
// and, apart from the scene, a coloured source for colour bakes:
//   mushroom-high-color.glb              mushroom-high with a smooth procedural COLOR_0 (float,
//                                        linear; see coloured()), one mesh in one node
// and textured sources for base-colour bakes (see textured()):
//   MODEL-high-textured.glb              MODEL-high (mushroom, nefertiti, lion-head) with planar
//                                        UVs and a procedural baseColorTexture
//
// Usage: make_gltf_assets DATA_DIR OUT_DIR
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/mesh/gltf_bytes.h"
#include "sigparam/image/png_io.h"
#include "sigparam/mesh/gltf_io.h"

namespace {

using sigparam::testing::appendRaw;
using sigparam::testing::base64;
using sigparam::testing::json;

struct Primitive {
  std::vector<float> position, normal, texcoord;  // 3, 3, 2 per vertex
  std::vector<uint32_t> indices;
  int material = 0;
  int vertices() const { return static_cast<int>(position.size() / 3); }
};

[[noreturn]] void die(std::string const& msg) {
  std::fprintf(stderr, "make_gltf_assets: %s\n", msg.c_str());
  std::exit(1);
}

sigparam::Mesh loadBundled(std::string const& path) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto loaded = sigparam::loadGltf(bytes, path);
  if (!loaded) die(loaded.status().toString());
  return std::move(loaded->mesh);
}

Primitive fromBundled(std::string const& path, int material) {
  sigparam::Mesh const m = loadBundled(path);
  Primitive p;
  p.material = material;
  Eigen::Vector3d const lo = m.V.colwise().minCoeff(), hi = m.V.colwise().maxCoeff();
  auto const& n = m.attributes.at("NORMAL");
  for (int v = 0; v < m.numVertices(); ++v) {
    for (int k = 0; k < 3; ++k) {
      p.position.push_back(float(m.V(v, k)));
      p.normal.push_back(float(n(v, k)));
    }
    for (int k = 0; k < 2; ++k) p.texcoord.push_back(float(0.05 + 0.9 * (m.V(v, k) - lo[k]) / (hi[k] - lo[k])));
  }
  for (int f = 0; f < m.numFaces(); ++f)
    for (int k = 0; k < 3; ++k) p.indices.push_back(uint32_t(m.F(f, k)));
  return p;
}

// The mesh at path with a smooth procedural COLOR_0: per channel two sinusoids of the position
// (normalized to its bounding box, t in [0, 1]³), 1-2.5 periods across the model, linear values in
// [0.05, 0.95].
std::string coloured(std::string const& path) {
  sigparam::Mesh m = loadBundled(path);
  Eigen::RowVector3d const lo = m.V.colwise().minCoeff(), hi = m.V.colwise().maxCoeff();
  double const tau = 2 * std::acos(-1.0);
  Eigen::MatrixXd colour(m.numVertices(), 3);
  for (int v = 0; v < m.numVertices(); ++v) {
    Eigen::RowVector3d const t = (m.V.row(v) - lo).cwiseQuotient(hi - lo);
    colour(v, 0) = 0.5 + 0.3 * std::sin(tau * (1.3 * t.x() + 0.4 * t.z())) + 0.15 * std::sin(tau * 2.1 * t.y() + 1.0);
    colour(v, 1) = 0.5 + 0.3 * std::sin(tau * (1.1 * t.y() - 0.6 * t.x()) + 2.0) + 0.15 * std::sin(tau * 1.7 * t.z() + 0.5);
    colour(v, 2) = 0.5 + 0.3 * std::sin(tau * (0.9 * t.z() + 0.8 * t.y()) + 4.0) + 0.15 * std::sin(tau * 2.3 * t.x() + 3.0);
  }
  m.attributes["COLOR_0"] = colour;
  sigparam::GltfWriteOptions options;
  options.generator = "sigparam make_gltf_assets";
  auto glb = sigparam::writeGlb(m, options);
  if (!glb) die(glb.status().toString());
  return *glb;
}

std::string texturePng() {
  sigparam::Image img(64, 64, 3);
  for (int j = 0; j < 64; ++j)
    for (int i = 0; i < 64; ++i) {
      double const checker = ((i / 8 + j / 8) % 2) ? 0.15 : 0.0;
      img.at(i, j, 0) = 0.2 + 0.6 * i / 63.0 + checker;
      img.at(i, j, 1) = 0.2 + 0.6 * j / 63.0;
      img.at(i, j, 2) = 0.8 - checker;
    }
  auto png = sigparam::encodePng(img, 8);
  if (!png) die(png.status().toString());
  return *png;
}

// A high-resolution mesh as a textured source (--signal-kind basecolor, --maps normal,basecolor):
// TEXCOORD_0 its planar projection along z into [0.05, 0.95]² (front and back share texels, as a
// projection bake does), and a 512² sRGB baseColorTexture with a procedural albedo: smooth colour
// waves of a few periods across the model under soft-edged spots of about a 24th of its width,
// details the geometry does not have.
std::string textured(std::string const& path) {
  sigparam::Mesh m = loadBundled(path);
  Eigen::Vector3d const lo = m.V.colwise().minCoeff(), hi = m.V.colwise().maxCoeff();
  m.UV.resize(m.numVertices(), 2);
  for (int v = 0; v < m.numVertices(); ++v)
    for (int k = 0; k < 2; ++k) m.UV(v, k) = 0.05 + 0.9 * (m.V(v, k) - lo[k]) / (hi[k] - lo[k]);
  constexpr int kSize = 512;
  sigparam::Image img(kSize, kSize, 3);
  for (int j = 0; j < kSize; ++j)
    for (int i = 0; i < kSize; ++i) {
      double const u = (i + 0.5) / kSize, v = (j + 0.5) / kSize;
      // spots on a 12 × 12 lattice, radius 0.3 cell, edge 0.1 cell wide
      double const cu = u * 12 - std::floor(u * 12) - 0.5, cv = v * 12 - std::floor(v * 12) - 0.5;
      double const d = std::sqrt(cu * cu + cv * cv);
      double const spot = std::clamp((0.35 - d) / 0.1, 0.0, 1.0);
      double const base[3] = {0.55 + 0.35 * std::sin(2 * M_PI * 2 * u), 0.5 + 0.3 * std::sin(2 * M_PI * 3 * v + 1),
                              0.45 + 0.3 * std::cos(2 * M_PI * (u + v))};
      double const ink[3] = {0.15, 0.1, 0.35};
      for (int k = 0; k < 3; ++k) img.at(i, j, k) = (1 - spot) * base[k] + spot * ink[k];
    }
  auto png = sigparam::encodePng(img, 8);
  if (!png) die(png.status().toString());
  sigparam::GltfWriteOptions wo;
  wo.material = sigparam::GltfWriteOptions::Material::kBaseColor;
  wo.embedded_png = *png;
  auto glb = sigparam::writeGlb(m, wo);
  if (!glb) die(glb.status().toString());
  return *glb;
}

// The accessors and buffer views of a document under construction, data appended to `bin`.
struct Builder {
  json views = json::array();
  json accessors = json::array();
  std::string bin;

  int view(size_t offset, int target = 0) {
    json v = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bin.size() - offset}};
    if (target) v["target"] = target;
    views.push_back(v);
    bin.append((4 - bin.size() % 4) % 4, '\0');
    return static_cast<int>(views.size() - 1);
  }
  int accessor(json a) {
    accessors.push_back(std::move(a));
    return static_cast<int>(accessors.size() - 1);
  }
  static json minMax(std::vector<float> const& values, int width, json a) {
    std::vector<float> mn(width, 1e30f), mx(width, -1e30f);
    for (size_t i = 0; i < values.size(); ++i) {
      mn[i % width] = std::min(mn[i % width], values[i]);
      mx[i % width] = std::max(mx[i % width], values[i]);
    }
    a["min"] = mn;
    a["max"] = mx;
    return a;
  }
  int floats(std::vector<float> const& values, int width, bool min_max) {
    size_t const offset = bin.size();
    for (float x : values) appendRaw(bin, x);
    json a = {{"bufferView", view(offset, 34962)}, {"componentType", 5126},
              {"count", values.size() / width}, {"type", width == 2 ? "VEC2" : "VEC3"}};
    return accessor(min_max ? minMax(values, width, a) : a);
  }
  int indices(std::vector<uint32_t> const& idx) {
    size_t const offset = bin.size();
    for (uint32_t i : idx) appendRaw(bin, static_cast<uint16_t>(i));
    return accessor({{"bufferView", view(offset, 34963)}, {"componentType", 5123},
                     {"count", idx.size()}, {"type", "SCALAR"}});
  }
};

// Plain primitives: one accessor per attribute.
json plainPrimitive(Primitive const& p, Builder& b) {
  return {{"attributes", {{"POSITION", b.floats(p.position, 3, true)},
                          {"NORMAL", b.floats(p.normal, 3, false)},
                          {"TEXCOORD_0", b.floats(p.texcoord, 2, false)}}},
          {"indices", b.indices(p.indices)},
          {"material", p.material}};
}

// A KHR_draco_mesh_compression primitive: the draco bitstream in a buffer view, accessors without
// one (their counts and POSITION's min/max from the decoded mesh, which may order and number the
// points differently).
json dracoPrimitive(Primitive const& p, Builder& b) {
  draco::Mesh dm;
  int const nv = p.vertices();
  dm.set_num_points(nv);
  auto add = [&](draco::GeometryAttribute::Type type, std::vector<float> const& values, int width) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, int8_t(width), draco::DT_FLOAT32, false, sizeof(float) * width, 0);
    int const id = dm.AddAttribute(ga, true, nv);
    for (int v = 0; v < nv; ++v)
      dm.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(v), &values[size_t(v) * width]);
    return dm.attribute(id)->unique_id();
  };
  uint32_t const pos = add(draco::GeometryAttribute::POSITION, p.position, 3);
  uint32_t const nrm = add(draco::GeometryAttribute::NORMAL, p.normal, 3);
  uint32_t const tex = add(draco::GeometryAttribute::TEX_COORD, p.texcoord, 2);
  for (size_t f = 0; f + 2 < p.indices.size(); f += 3)
    dm.AddFace({draco::PointIndex(p.indices[f]), draco::PointIndex(p.indices[f + 1]),
                draco::PointIndex(p.indices[f + 2])});
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 14);
  enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, 10);
  enc.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, 12);
  enc.SetSpeedOptions(5, 5);
  draco::EncoderBuffer out;
  if (!enc.EncodeMeshToBuffer(dm, &out).ok()) die("draco encoding failed");
  draco::DecoderBuffer in;
  in.Init(out.data(), out.size());
  auto decoded = draco::Decoder().DecodeMeshFromBuffer(&in);
  if (!decoded.ok()) die("draco decoding of our own encoding failed");
  draco::Mesh const& d = *decoded.value();
  std::vector<float> positions;
  draco::PointAttribute const* dp = d.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  for (uint32_t v = 0; v < d.num_points(); ++v) {
    float x[3];
    dp->ConvertValue<float, 3>(dp->mapped_index(draco::PointIndex(v)), x);
    positions.insert(positions.end(), x, x + 3);
  }
  size_t const offset = b.bin.size();
  b.bin.append(out.data(), out.size());
  int const view = b.view(offset);
  int const count = int(d.num_points());
  json const pa = Builder::minMax(positions, 3, {{"componentType", 5126}, {"count", count}, {"type", "VEC3"}});
  return {{"attributes", {{"POSITION", b.accessor(pa)},
                          {"NORMAL", b.accessor({{"componentType", 5126}, {"count", count}, {"type", "VEC3"}})},
                          {"TEXCOORD_0", b.accessor({{"componentType", 5126}, {"count", count}, {"type", "VEC2"}})}}},
          {"indices", b.accessor({{"componentType", 5123}, {"count", d.num_faces() * 3}, {"type", "SCALAR"}})},
          {"material", p.material},
          {"extensions", {{"KHR_draco_mesh_compression",
                           {{"bufferView", view},
                            {"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", tex}}}}}}}};
}

// The scene's document with `primitive` writing each primitive's data.
template <typename MakePrimitive>
json scene(std::vector<Primitive> const& prims, Builder& b, MakePrimitive primitive) {
  double const pi = std::acos(-1.0);
  json doc = {{"asset", {{"version", "2.0"}, {"generator", "sigparam make_gltf_assets"}}}};
  doc["meshes"] = json::array({{{"name", "Mushroom"}, {"primitives", json::array({primitive(prims[0], b)})}},
                               {{"name", "Nefertiti"}, {"primitives", json::array({primitive(prims[1], b)})}}});
  doc["nodes"] = json::array(
      {{{"name", "Root"},
        {"translation", {0.0, 0.5, 0.0}},
        {"rotation", {0.0, std::sin(pi / 18), 0.0, std::cos(pi / 18)}},  // 20° about y
        {"scale", {1.0, 1.0, 1.0}},
        {"children", {1, 2, 3}}},
       {{"name", "MushroomA"}, {"mesh", 0}, {"translation", {-1.2, 0.0, 0.0}}},
       {{"name", "MushroomB"},
        {"mesh", 0},
        {"translation", {1.2, 0.0, 0.0}},
        {"rotation", {0.0, 0.0, std::sin(pi / 4), std::cos(pi / 4)}},  // 90° about z
        {"scale", {0.8, 0.8, 0.8}}},
       {{"name", "Nefertiti"}, {"mesh", 1}, {"translation", {0.0, 0.0, -3.0}}, {"scale", {0.25, 0.25, 0.25}}}});
  doc["scenes"] = json::array({{{"name", "Scene"}, {"nodes", {0}}}});
  doc["scene"] = 0;
  doc["materials"] = json::array(
      {{{"name", "Cap"},
        {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"baseColorFactor", {1.0, 0.8, 0.6, 1.0}},
                                  {"metallicFactor", 0.0}}}},
       {{"name", "Stone"},
        {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"baseColorFactor", {0.7, 0.7, 0.7, 1.0}},
                                  {"metallicFactor", 0.0}}}}});
  doc["samplers"] = json::array({{{"magFilter", 9729}, {"minFilter", 9987}, {"wrapS", 10497}, {"wrapT", 10497}}});
  doc["textures"] = json::array({{{"sampler", 0}, {"source", 0}}});
  return doc;
}

void write(std::filesystem::path const& path, std::string const& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  if (!out) die("cannot write " + path.string());
}

// Puts the builder's buffer views and accessors into doc (its buffer and image are set by main).
void finish(json& doc, Builder const& b) {
  doc["bufferViews"] = b.views;
  doc["accessors"] = b.accessors;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) die("usage: make_gltf_assets DATA_DIR OUT_DIR");
  std::filesystem::path const data = argv[1], out = argv[2];
  std::filesystem::create_directories(out);
  std::vector<Primitive> const prims = {fromBundled((data / "mushroom-low.glb").string(), 0),
                                        fromBundled((data / "nefertiti-low.glb").string(), 1)};
  std::string const png = texturePng();
  write(out / "scene.png", png);

  {  // scene.gltf + scene.bin + scene.png
    Builder b;
    json doc = scene(prims, b, plainPrimitive);
    finish(doc, b);
    doc["buffers"] = json::array({{{"uri", "scene.bin"}, {"byteLength", b.bin.size()}}});
    doc["images"] = json::array({{{"uri", "scene.png"}}});
    write(out / "scene.bin", b.bin);
    write(out / "scene.gltf", doc.dump(2));
  }
  {  // scene-embedded.gltf
    Builder b;
    json doc = scene(prims, b, plainPrimitive);
    finish(doc, b);
    doc["buffers"] = json::array(
        {{{"uri", "data:application/octet-stream;base64," + base64(b.bin)}, {"byteLength", b.bin.size()}}});
    doc["images"] = json::array({{{"uri", "data:image/png;base64," + base64(png)}}});
    write(out / "scene-embedded.gltf", doc.dump(2));
  }
  // scene.glb and scene-draco.glb: the image in a buffer view after the geometry.
  for (bool draco : {false, true}) {
    Builder b;
    json doc = draco ? scene(prims, b, dracoPrimitive) : scene(prims, b, plainPrimitive);
    size_t const offset = b.bin.size();
    b.bin += png;
    doc["images"] = json::array({{{"bufferView", b.view(offset)}, {"mimeType", "image/png"}}});
    finish(doc, b);
    doc["buffers"] = json::array({{{"byteLength", b.bin.size()}}});
    if (draco) {
      doc["extensionsUsed"] = json::array({"KHR_draco_mesh_compression"});
      doc["extensionsRequired"] = json::array({"KHR_draco_mesh_compression"});
    }
    write(out / (draco ? "scene-draco.glb" : "scene.glb"), sigparam::testing::makeGlb(doc, b.bin));
  }
  write(out / "mushroom-high-color.glb", coloured((data / "mushroom-high.glb").string()));
  for (char const* model : {"mushroom", "nefertiti", "lion-head"})
    write(out / (std::string(model) + "-high-textured.glb"), textured((data / (std::string(model) + "-high.glb")).string()));
  return 0;
}
