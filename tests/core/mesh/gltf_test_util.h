// Helpers for the mesh tests: build and take apart GLB / glTF files in code.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/signal/test_meshes.h"
#include "sigparam/mesh/gltf_io.h"

namespace sigparam::testing {

using nlohmann::json;

inline std::string readFile(std::string const& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::string dataPath(std::string const& file) {
  return std::string(SIGPARAM_TEST_DATA_DIR) + "/" + file;
}

inline void putU32(std::string& s, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) s[at + i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}
inline uint32_t getU32(std::string const& s, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t(static_cast<unsigned char>(s[at + i])) << (8 * i);
  return v;
}

// GLB from a JSON document and a BIN payload (both padded to 4 bytes).
inline std::string makeGlb(json const& doc, std::string bin, bool with_bin = true) {
  std::string text = doc.dump();
  text.append((4 - text.size() % 4) % 4, ' ');
  bin.append((4 - bin.size() % 4) % 4, '\0');
  std::string g(12, '\0');
  putU32(g, 0, 0x46546C67);
  putU32(g, 4, 2);
  std::string jh(8, '\0');
  putU32(jh, 0, uint32_t(text.size()));
  putU32(jh, 4, 0x4E4F534A);
  g += jh + text;
  if (with_bin) {
    std::string bh(8, '\0');
    putU32(bh, 0, uint32_t(bin.size()));
    putU32(bh, 4, 0x004E4942);
    g += bh + bin;
  }
  putU32(g, 8, uint32_t(g.size()));
  return g;
}

// Splits a well-formed GLB into its JSON document and BIN payload.
inline void splitGlb(std::string const& glb, json& doc, std::string& bin) {
  uint32_t const jl = getU32(glb, 12);
  doc = json::parse(glb.substr(20, jl));
  bin.clear();
  if (glb.size() > 20 + jl) {
    uint32_t const bl = getU32(glb, 20 + jl);
    bin = glb.substr(20 + jl + 8, bl);
  }
}

inline std::string base64(std::string const& in) {
  static char const* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) out.push_back(t[(v >> (6 * k)) & 63]);
  }
  if (i + 1 == in.size()) {
    uint32_t v = uint8_t(in[i]) << 16;
    out += {t[(v >> 18) & 63], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += {t[(v >> 18) & 63], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

template <typename T>
void appendRaw(std::string& bin, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  bin.append(b, sizeof(T));
}

// A small closed mesh: tetrahedron, 4 vertices, 4 faces, counter-clockwise seen from outside.
inline Mesh tetrahedron() {
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.F.resize(4, 3);
  m.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  return m;
}

// A glTF document assembled in code: primitives are appended with their accessors (float32
// POSITION with min/max, float32 NORMAL when the mesh has one, uint32 indices) to one BIN payload.
class GlbAssembler {
 public:
  json doc = {{"asset", {{"version", "2.0"}}}};

  // Appends mesh's vertices and faces; returns the primitive object (attributes, indices).
  json primitive(Mesh const& mesh) {
    json attributes;
    attributes["POSITION"] = floats(mesh.V, true);
    if (auto it = mesh.attributes.find("NORMAL"); it != mesh.attributes.end())
      attributes["NORMAL"] = floats(it->second, false);
    size_t const offset = bin_.size();
    for (int f = 0; f < mesh.numFaces(); ++f)
      for (int k = 0; k < 3; ++k) appendRaw(bin_, static_cast<uint32_t>(mesh.F(f, k)));
    int const indices = view(offset, 34963, 5125, mesh.numFaces() * 3, "SCALAR");
    return {{"attributes", attributes}, {"indices", indices}};
  }

  // The GLB: doc with its buffer, buffer views and accessors.
  std::string glb() const {
    json d = doc;
    d["buffers"] = json::array({{{"byteLength", (bin_.size() + 3) / 4 * 4}}});
    d["bufferViews"] = views_;
    d["accessors"] = accessors_;
    return makeGlb(d, bin_);
  }

 private:
  template <typename M>
  int floats(M const& values, bool min_max) {
    size_t const offset = bin_.size();
    json mn = json::array(), mx = json::array();
    for (Eigen::Index k = 0; k < values.cols(); ++k) {
      mn.push_back(double(float(values.col(k).minCoeff())));
      mx.push_back(double(float(values.col(k).maxCoeff())));
    }
    for (Eigen::Index v = 0; v < values.rows(); ++v)
      for (Eigen::Index k = 0; k < values.cols(); ++k) appendRaw(bin_, static_cast<float>(values(v, k)));
    int const a = view(offset, 34962, 5126, int(values.rows()), "VEC3");
    if (min_max) {
      accessors_[size_t(a)]["min"] = mn;
      accessors_[size_t(a)]["max"] = mx;
    }
    return a;
  }
  int view(size_t offset, int target, int component, int count, char const* type) {
    views_.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bin_.size() - offset},
                      {"target", target}});
    accessors_.push_back({{"bufferView", views_.size() - 1}, {"componentType", component},
                          {"count", count}, {"type", type}});
    return static_cast<int>(accessors_.size() - 1);
  }
  std::string bin_;
  json views_ = json::array();
  json accessors_ = json::array();
};

// test_meshes.h's sphereMesh(n) with unit NORMAL, scaled by `radius` and moved by `center`.
inline Mesh sphere(int n, double radius = 1, Eigen::Vector3d const& center = Eigen::Vector3d::Zero()) {
  Mesh m = test::sphereMesh(n);
  Eigen::MatrixXd normal = m.V;
  normal.rowwise().normalize();
  m.attributes["NORMAL"] = normal;
  m.V = (m.V * radius).rowwise() + center.transpose();
  return m;
}

// A scene with a two-level node hierarchy (docs/FORMAT.md §1), every transform kind and
// instancing:
//   scene 0 "Main" (default): [0, 3]; scene 1 "Alt": [3]
//   node 0 "Rig"    translation + rotation (30° about z) + non-uniform scale, children [1, 2], extras
//   node 1 "Body"   matrix (90° about x, scale 1.5, translation), mesh 0 "Pair"
//   node 2 "Arm"    rotation (90° about y) + translation, mesh 1 "Blob"
//   node 3 "Twin"   translation + mirroring scale (-1, 1, 1), mesh 1 "Blob" again, children [4]
//   node 4 "Marker" translation only, no mesh, extras
//   mesh 0 "Pair": a sphere (sphere(sphere_n)) and a grid_n×grid_n grid above it as two
//                  primitives, extras
//   mesh 1 "Blob": a small sphere (sphere(blob_n)).
inline std::string hierarchyGlb(int sphere_n = 3, int grid_n = 4, int blob_n = 2) {
  GlbAssembler g;
  double const pi = std::acos(-1.0);
  double const s15 = std::sin(pi / 12), c15 = std::cos(pi / 12), h = std::sqrt(0.5);
  // A grid in z = 1.5, above the sphere, so that no vertex of the two coincides; NORMAL +z.
  Mesh plane = test::gridMesh(grid_n, grid_n, -0.5, 0.5, -0.5, 0.5, false, 0, 1.5);
  plane.attributes["NORMAL"] = Eigen::MatrixXd::Zero(plane.V.rows(), 3);
  plane.attributes["NORMAL"].col(2).setOnes();
  g.doc["meshes"] = json::array(
      {{{"name", "Pair"},
        {"extras", {{"kind", "pair"}}},
        {"primitives",
         json::array({g.primitive(sphere(sphere_n)), g.primitive(plane)})}},
       {{"name", "Blob"},
        {"primitives", json::array({g.primitive(sphere(blob_n, 0.5, {0, 0, 1}))})}}});
  g.doc["nodes"] = json::array(
      {{{"name", "Rig"},
        {"translation", {1, 2, 3}},
        {"rotation", {0, 0, s15, c15}},
        {"scale", {2, 0.5, 1.5}},
        {"children", {1, 2}},
        {"extras", {{"role", "root"}, {"id", 7}}}},
       {{"name", "Body"},
        {"matrix", {1.5, 0, 0, 0, 0, 0, 1.5, 0, 0, -1.5, 0, 0, 0, 1, 0, 1}},
        {"mesh", 0}},
       {{"name", "Arm"}, {"rotation", {0, h, 0, h}}, {"translation", {0, 0, 2}}, {"mesh", 1}},
       {{"name", "Twin"},
        {"translation", {-4, 0, 0}},
        {"scale", {-1, 1, 1}},
        {"mesh", 1},
        {"children", {4}}},
       {{"name", "Marker"}, {"translation", {0, 1, 0}}, {"extras", {{"note", "no mesh"}}}}});
  g.doc["scenes"] = json::array({{{"name", "Main"}, {"nodes", {0, 3}}},
                                 {{"name", "Alt"}, {"nodes", {3}}}});
  g.doc["scene"] = 0;
  return g.glb();
}

// Asserts that r is an error of `code` whose message contains every one of `parts`.
template <typename R>
void expectError(R const& r, StatusCode code, std::vector<std::string> const& parts) {
  ASSERT_FALSE(r.isOk()) << "expected an error containing '" << (parts.empty() ? "" : parts[0])
                         << "'";
  EXPECT_EQ(r.status().code(), code) << r.status().toString();
  for (auto const& p : parts)
    EXPECT_NE(r.status().message().find(p), std::string::npos)
        << "message '" << r.status().message() << "' lacks '" << p << "'";
}

}  // namespace sigparam::testing
