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
#include <unordered_map>
#include <vector>

#include "core/mesh/gltf_bytes.h"
#include "core/signal/test_meshes.h"
#include "sigparam/mesh/gltf_io.h"

namespace sigparam::testing {

using nlohmann::json;

inline std::string dataPath(std::string const& file) {
  return std::string(SIGPARAM_TEST_DATA_DIR) + "/" + file;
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

// A file of the glTF assets tests/assets makes (the CTest fixture gltf_assets).
inline std::string assetPath(std::string const& file) {
  return std::string(SIGPARAM_GLTF_ASSETS_DIR) + "/" + file;
}

// The triangles of a that have no triangle of b of their own, in any order and with any vertex
// numbering: each triangle of a is matched to an unmatched one of b, corner by corner in the same
// cyclic order (the same orientation), with positions within pos_tol, NORMAL within normal_tol and
// TEXCOORD_0 within uv_tol (the largest coordinate difference; 0 asks for equal values). Both
// meshes must have NORMAL and TEXCOORD_0 (else every triangle counts as unmatched).
inline int unmatchedTriangles(Mesh const& a, Mesh const& b, double pos_tol, double normal_tol, double uv_tol) {
  if (!a.hasUV() || !b.hasUV() || !a.hasAttribute("NORMAL") || !b.hasAttribute("NORMAL")) return a.numFaces();
  auto const& na = a.attributes.at("NORMAL");
  auto const& nb = b.attributes.at("NORMAL");
  auto centroid = [](Mesh const& m, int f) {
    return ((m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))) / 3.0).eval();
  };
  // b's triangles bucketed by centroid on a grid of cells larger than the tolerance.
  double const cell = std::max(4 * pos_tol, 1e-6 * boundingBoxDiagonal(b)) + 1e-12;
  auto key = [&](Eigen::RowVector3d const& c, int dx, int dy, int dz) {
    return std::to_string(int64_t(std::floor(c[0] / cell)) + dx) + "," +
           std::to_string(int64_t(std::floor(c[1] / cell)) + dy) + "," +
           std::to_string(int64_t(std::floor(c[2] / cell)) + dz);
  };
  std::unordered_map<std::string, std::vector<int>> grid;
  for (int g = 0; g < b.numFaces(); ++g) grid[key(centroid(b, g), 0, 0, 0)].push_back(g);
  std::vector<char> used(size_t(b.numFaces()), 0);
  auto corners = [&](int f, int g, int r) {  // a's corner k against b's corner (k + r) % 3
    for (int k = 0; k < 3; ++k) {
      int const va = a.F(f, k), vb = b.F(g, (k + r) % 3);
      if ((a.V.row(va) - b.V.row(vb)).cwiseAbs().maxCoeff() > pos_tol) return false;
      if ((na.row(va) - nb.row(vb)).cwiseAbs().maxCoeff() > normal_tol) return false;
      if ((a.UV.row(va) - b.UV.row(vb)).cwiseAbs().maxCoeff() > uv_tol) return false;
    }
    return true;
  };
  int unmatched = 0;
  for (int f = 0; f < a.numFaces(); ++f) {
    Eigen::RowVector3d const c = centroid(a, f);
    bool found = false;
    for (int dx = -1; dx <= 1 && !found; ++dx)
      for (int dy = -1; dy <= 1 && !found; ++dy)
        for (int dz = -1; dz <= 1 && !found; ++dz) {
          auto it = grid.find(key(c, dx, dy, dz));
          if (it == grid.end()) continue;
          for (int g : it->second) {
            if (used[size_t(g)]) continue;
            for (int r = 0; r < 3 && !found; ++r) found = corners(f, g, r);
            if (found) {
              used[size_t(g)] = 1;
              break;
            }
          }
        }
    unmatched += !found;
  }
  return unmatched;
}

// a and b hold the same triangles (unmatchedTriangles, with the same face count).
inline void expectSameTriangles(Mesh const& a, Mesh const& b, double pos_tol, double normal_tol,
                                double uv_tol) {
  EXPECT_EQ(a.numFaces(), b.numFaces());
  EXPECT_EQ(unmatchedTriangles(a, b, pos_tol, normal_tol, uv_tol), 0);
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
