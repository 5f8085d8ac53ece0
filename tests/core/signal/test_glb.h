// Test-only minimal GLB reader (POSITION / NORMAL float32, uint32 or uint16 indices, one or more
// primitives) until mesh/gltf_io.h exists. Not for untrusted data.
#pragma once

#include <tiny_gltf.h>

#include <string>

#include "sigparam/mesh/mesh.h"

namespace sigparam::test {

inline bool loadTestGlb(std::string const& path, Mesh* mesh, std::string* error) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string warn;
  if (!loader.LoadBinaryFromFile(&model, error, &warn, path)) return false;
  auto floatData = [&](int accessor_index, int comps, Eigen::MatrixXd* out) -> bool {
    tinygltf::Accessor const& acc = model.accessors[accessor_index];
    if (acc.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) return false;
    tinygltf::BufferView const& bv = model.bufferViews[acc.bufferView];
    tinygltf::Buffer const& buf = model.buffers[bv.buffer];
    size_t const stride = bv.byteStride ? bv.byteStride : sizeof(float) * comps;
    unsigned char const* base = buf.data.data() + bv.byteOffset + acc.byteOffset;
    out->resize(static_cast<Eigen::Index>(acc.count), comps);
    for (size_t i = 0; i < acc.count; ++i) {
      float const* f = reinterpret_cast<float const*>(base + i * stride);
      for (int c = 0; c < comps; ++c) (*out)(static_cast<Eigen::Index>(i), c) = f[c];
    }
    return true;
  };
  Eigen::MatrixXd V_all, N_all;
  std::vector<int> tri;
  bool all_normals = true;
  for (auto const& m : model.meshes) {
    for (auto const& prim : m.primitives) {
      if (prim.mode != -1 && prim.mode != TINYGLTF_MODE_TRIANGLES) continue;
      Eigen::MatrixXd V, N;
      if (!prim.attributes.count("POSITION") || !floatData(prim.attributes.at("POSITION"), 3, &V)) {
        *error = "no float POSITION";
        return false;
      }
      int const offset = static_cast<int>(V_all.rows());
      bool has_n = prim.attributes.count("NORMAL") && floatData(prim.attributes.at("NORMAL"), 3, &N);
      all_normals = all_normals && has_n;
      Eigen::MatrixXd V2(V_all.rows() + V.rows(), 3);
      V2 << V_all, V;
      V_all = V2;
      if (has_n) {
        Eigen::MatrixXd N2(N_all.rows() + N.rows(), 3);
        N2 << N_all, N;
        N_all = N2;
      }
      tinygltf::Accessor const& acc = model.accessors[prim.indices];
      tinygltf::BufferView const& bv = model.bufferViews[acc.bufferView];
      unsigned char const* base =
          model.buffers[bv.buffer].data.data() + bv.byteOffset + acc.byteOffset;
      for (size_t i = 0; i < acc.count; ++i) {
        int idx;
        if (acc.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
          idx = static_cast<int>(reinterpret_cast<uint32_t const*>(base)[i]);
        } else if (acc.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
          idx = reinterpret_cast<uint16_t const*>(base)[i];
        } else {
          *error = "unsupported index type";
          return false;
        }
        tri.push_back(offset + idx);
      }
    }
  }
  mesh->V = V_all;
  mesh->F.resize(static_cast<Eigen::Index>(tri.size() / 3), 3);
  for (size_t i = 0; i < tri.size(); ++i) mesh->F(static_cast<Eigen::Index>(i / 3), i % 3) = tri[i];
  mesh->attributes.clear();
  if (all_normals && N_all.rows() == V_all.rows()) mesh->attributes["NORMAL"] = N_all;
  mesh->face_primitive.assign(static_cast<size_t>(mesh->numFaces()), 0);
  return true;
}

inline std::string testDataPath(std::string const& name) {
  return std::string(SIGPARAM_TEST_DATA_DIR) + "/" + name;
}

}  // namespace sigparam::test
