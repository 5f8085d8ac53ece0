// Test/bench support for param: a minimal GLB reader (POSITION float32 + uint16/uint32 indices, node
// transforms ignored), welding, hole filling, and analytic per-face tensors of a quadratic signal of the
// 3-D position (exact Hessians and exact IMT integrals), so param can be tested independently of the
// metric/ and mesh-IO code. Header-only so the benchmark can include it too.
#pragma once

#include <tiny_gltf.h>

#include <Eigen/Dense>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "sigparam/mesh/topology.h"
#include "sigparam/param/chart_problem.h"
#include "sigparam/param/embedding.h"

namespace sigparam::param_test {

struct SimpleMesh {
  MatrixX3i F;
  MatrixX3d V;
};

inline std::string dataPath(std::string const& name) {
  return std::string(SIGPARAM_TEST_DATA_DIR) + "/" + name;
}

// Reads all triangle primitives, welds vertices with identical positions, drops unused vertices.
inline SimpleMesh loadGlb(std::string const& path) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  SimpleMesh out;
  if (!loader.LoadBinaryFromFile(&model, &err, &warn, path)) return out;
  std::vector<Eigen::Vector3d> pos;
  std::vector<Eigen::Vector3i> tri;
  auto accessorBytes = [&](int index, int* count, int* stride, int* type) -> unsigned char const* {
    tinygltf::Accessor const& a = model.accessors[index];
    tinygltf::BufferView const& bv = model.bufferViews[a.bufferView];
    tinygltf::Buffer const& b = model.buffers[bv.buffer];
    *count = static_cast<int>(a.count);
    *stride = a.ByteStride(bv);
    *type = a.componentType;
    return b.data.data() + bv.byteOffset + a.byteOffset;
  };
  for (auto const& mesh : model.meshes)
    for (auto const& prim : mesh.primitives) {
      if (prim.mode != TINYGLTF_MODE_TRIANGLES || !prim.attributes.count("POSITION")) continue;
      int count, stride, type;
      unsigned char const* p = accessorBytes(prim.attributes.at("POSITION"), &count, &stride, &type);
      int const base = static_cast<int>(pos.size());
      for (int i = 0; i < count; ++i) {
        float xyz[3];
        std::memcpy(xyz, p + static_cast<size_t>(i) * stride, sizeof xyz);
        pos.emplace_back(xyz[0], xyz[1], xyz[2]);
      }
      if (prim.indices < 0) {
        for (int i = 0; i + 2 < count; i += 3) tri.emplace_back(base + i, base + i + 1, base + i + 2);
        continue;
      }
      unsigned char const* q = accessorBytes(prim.indices, &count, &stride, &type);
      std::vector<int> idx(count);
      for (int i = 0; i < count; ++i) {
        if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
          uint32_t v;
          std::memcpy(&v, q + static_cast<size_t>(i) * stride, 4);
          idx[i] = static_cast<int>(v);
        } else if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
          uint16_t v;
          std::memcpy(&v, q + static_cast<size_t>(i) * stride, 2);
          idx[i] = v;
        } else {
          idx[i] = q[i * stride];
        }
      }
      for (int i = 0; i + 2 < count; i += 3)
        tri.emplace_back(base + idx[i], base + idx[i + 1], base + idx[i + 2]);
    }
  Mesh m;
  m.V.resize(static_cast<int>(pos.size()), 3);
  for (size_t i = 0; i < pos.size(); ++i) m.V.row(static_cast<int>(i)) = pos[i].transpose();
  std::vector<int> const weld = weldByPosition(m);
  std::vector<int> remap(pos.size(), -1);
  std::vector<Eigen::Vector3i> faces;
  for (auto const& t : tri) {
    Eigen::Vector3i w(weld[t[0]], weld[t[1]], weld[t[2]]);
    if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) continue;
    faces.push_back(w);
  }
  int n = 0;
  for (auto const& t : faces)
    for (int i = 0; i < 3; ++i)
      if (remap[t[i]] < 0) remap[t[i]] = n++;
  out.V.resize(n, 3);
  for (size_t i = 0; i < pos.size(); ++i)
    if (remap[i] >= 0) out.V.row(remap[i]) = pos[i].transpose();
  out.F.resize(static_cast<int>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int i = 0; i < 3; ++i) out.F(static_cast<int>(f), i) = remap[faces[f][i]];
  return out;
}

// Fills every boundary loop except the longest with a fan around its centroid: a disk with holes
// becomes a disk.
inline SimpleMesh fillHoles(SimpleMesh m) {
  auto loops = boundaryLoops(m.F, static_cast<int>(m.V.rows()));
  if (!loops || loops->size() <= 1) return m;
  size_t longest = 0;
  for (size_t i = 1; i < loops->size(); ++i)
    if ((*loops)[i].size() > (*loops)[longest].size()) longest = i;
  std::vector<Eigen::Vector3i> extra;
  std::vector<Eigen::RowVector3d> extra_v;
  int nv = static_cast<int>(m.V.rows());
  for (size_t i = 0; i < loops->size(); ++i) {
    if (i == longest) continue;
    auto const& loop = (*loops)[i];
    Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
    for (int v : loop) c += m.V.row(v);
    c /= static_cast<double>(loop.size());
    int const center = nv++;
    extra_v.push_back(c);
    for (size_t k = 0; k < loop.size(); ++k)
      extra.emplace_back(loop[(k + 1) % loop.size()], loop[k], center);
  }
  SimpleMesh out;
  out.V.resize(nv, 3);
  out.V.topRows(m.V.rows()) = m.V;
  for (size_t i = 0; i < extra_v.size(); ++i) out.V.row(m.V.rows() + i) = extra_v[i];
  out.F.resize(m.F.rows() + static_cast<int>(extra.size()), 3);
  out.F.topRows(m.F.rows()) = m.F;
  for (size_t i = 0; i < extra.size(); ++i) out.F.row(m.F.rows() + i) = extra[i].transpose();
  return out;
}

// A 3-channel quadratic signal of the position: g_k(p) = pᵀ·A_k·p + b_kᵀ·p in coordinates normalized
// by the bounding box (so its derivatives have similar magnitude on every model).
struct QuadraticSignal {
  std::vector<Eigen::Matrix3d> A;  // symmetric
  std::vector<Eigen::Vector3d> b;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double scale = 1;
  static QuadraticSignal make(MatrixX3d const& V, double anisotropy = 1) {
    QuadraticSignal s;
    s.center = V.colwise().mean().transpose();
    s.scale = 1 / std::max(1e-300, (V.colwise().maxCoeff() - V.colwise().minCoeff()).maxCoeff());
    Eigen::Matrix3d A0;
    A0 << 4 * anisotropy, 0.5, 0.2, 0.5, 1, -0.3, 0.2, -0.3, -0.5;
    Eigen::Matrix3d A1;
    A1 << 0.3, 1.5, 0, 1.5, -1, 0.4, 0, 0.4, 2;
    Eigen::Matrix3d A2 = Eigen::Matrix3d::Zero();
    A2(2, 2) = 3;
    s.A = {A0, A1, A2};
    s.b = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0.5), Eigen::Vector3d(0.2, 0.2, 0.2)};
    return s;
  }
};

// Fills htilde (exact: H̃ = area·Σ_k h_k h_kᵀ with the constant 2-D Hessian of g_k in the face frame) and
// imt (exact integral of ∇g∇gᵀ, ∇g linear over the face) for a problem built by makeChartProblem.
inline void addQuadraticSignalTensors(ChartProblem& p, QuadraticSignal const& s) {
  int const nf = static_cast<int>(p.F.rows());
  p.htilde.assign(nf, Eigen::Matrix3d::Zero());
  p.imt.assign(nf, Eigen::Matrix2d::Zero());
  for (int f = 0; f < nf; ++f) {
    Eigen::Vector3d const p0 = p.V.row(p.F(f, 0)).transpose();
    Eigen::Vector3d const e1 = p.V.row(p.F(f, 1)).transpose() - p0;
    Eigen::Vector3d const e2 = p.V.row(p.F(f, 2)).transpose() - p0;
    Eigen::Vector3d const d1 = e1.normalized();
    Eigen::Vector3d const d2 = (e2 - e2.dot(d1) * d1).normalized();
    Eigen::Matrix<double, 3, 2> E;
    E << d1, d2;
    for (size_t k = 0; k < s.A.size(); ++k) {
      // g(p) = q(s·(p − c)): Hessian in p is 2·s²·A, gradient s·(2·A·s·(p − c) + b).
      Eigen::Matrix2d const H2 = E.transpose() * (2 * s.scale * s.scale * s.A[k]) * E;
      Eigen::Vector3d h(H2(0, 0), H2(0, 1), H2(1, 1));
      p.htilde[f] += p.area[f] * h * h.transpose();
      Eigen::Vector2d g[3];
      Eigen::Vector2d gs = Eigen::Vector2d::Zero();
      for (int i = 0; i < 3; ++i) {
        Eigen::Vector3d const x = p.V.row(p.F(f, i)).transpose();
        g[i] = E.transpose() * (s.scale * (2 * s.A[k] * (s.scale * (x - s.center)) + s.b[k]));
        gs += g[i];
      }
      Eigen::Matrix2d M = gs * gs.transpose();
      for (int i = 0; i < 3; ++i) M += g[i] * g[i].transpose();
      p.imt[f] += p.area[f] / 12 * M;
    }
  }
}

// Removes the first face none of whose vertices is on the boundary (punches a hole).
inline SimpleMesh removeInteriorFace(SimpleMesh m) {
  auto loops = boundaryLoops(m.F, static_cast<int>(m.V.rows()));
  std::vector<char> on(m.V.rows(), 0);
  if (loops)
    for (auto const& l : *loops)
      for (int v : l) on[v] = 1;
  for (int f = 0; f < m.F.rows(); ++f) {
    if (on[m.F(f, 0)] || on[m.F(f, 1)] || on[m.F(f, 2)]) continue;
    MatrixX3i F(m.F.rows() - 1, 3);
    F.topRows(f) = m.F.topRows(f);
    F.bottomRows(m.F.rows() - 1 - f) = m.F.bottomRows(m.F.rows() - 1 - f);
    m.F = F;
    break;
  }
  return m;
}

inline ChartProblem loadChartProblem(std::string const& name, bool fill_holes = true) {
  SimpleMesh m = loadGlb(dataPath(name));
  if (fill_holes) m = fillHoles(m);
  ChartProblem p = makeChartProblem(m.F, m.V);
  addQuadraticSignalTensors(p, QuadraticSignal::make(p.V));
  return p;
}

}  // namespace sigparam::param_test
