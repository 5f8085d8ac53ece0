#include "sigparam/mesh/mesh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <string>
#include <type_traits>

namespace sigparam {

double faceArea(Mesh const& mesh, int f) {
  Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)).transpose();
  Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1)).transpose();
  Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2)).transpose();
  return 0.5 * (b - a).cross(c - a).norm();
}

double surfaceArea(Mesh const& mesh) {
  double s = 0;
  for (int f = 0; f < mesh.numFaces(); ++f) s += faceArea(mesh, f);
  return s;
}

double boundingBoxDiagonal(Mesh const& mesh) {
  if (mesh.V.rows() == 0) return 0;
  return (mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff()).norm();
}

Mesh subMesh(Mesh const& mesh, std::vector<int> const& faces, std::vector<int>* vertex_of) {
  std::vector<int> index(size_t(mesh.numVertices()), -1), old;
  Mesh out;
  out.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      int const v = mesh.F(faces[i], k);
      if (index[size_t(v)] < 0) {
        index[size_t(v)] = static_cast<int>(old.size());
        old.push_back(v);
      }
      out.F(Eigen::Index(i), k) = index[size_t(v)];
    }
  }
  auto rows = [&](auto const& m) {
    std::decay_t<decltype(m)> r(static_cast<Eigen::Index>(old.size()), m.cols());
    for (size_t i = 0; i < old.size(); ++i) r.row(Eigen::Index(i)) = m.row(old[i]);
    return r;
  };
  out.V = rows(mesh.V);
  if (mesh.hasUV()) out.UV = rows(mesh.UV);
  for (auto const& [name, a] : mesh.attributes)
    if (a.rows() == mesh.V.rows()) out.attributes[name] = rows(a);
  if (mesh.face_primitive.size() == size_t(mesh.numFaces()))
    for (int f : faces) out.face_primitive.push_back(mesh.face_primitive[size_t(f)]);
  if (vertex_of) *vertex_of = std::move(old);
  return out;
}

Result<Mesh> mergeMeshes(std::vector<Mesh> const& parts, std::vector<std::vector<int>> const& faces, int num_faces) {
  if (parts.empty() || parts.size() != faces.size()) return invalidArgument("mergeMeshes: one face list per part");
  Mesh out;
  Eigen::Index vertices = 0;
  bool const uv = parts[0].hasUV();
  bool primitives = true;
  for (size_t p = 0; p < parts.size(); ++p) {
    Mesh const& m = parts[p];
    if (faces[p].size() != size_t(m.numFaces())) return invalidArgument("mergeMeshes: part " + std::to_string(p) + ": face list of another size");
    if (m.hasUV() != uv) return invalidArgument("mergeMeshes: some parts have UVs and some do not");
    if (m.attributes.size() != parts[0].attributes.size())
      return invalidArgument("mergeMeshes: part " + std::to_string(p) + " has other attributes");
    for (auto const& [name, a] : parts[0].attributes) {
      auto const it = m.attributes.find(name);
      if (it == m.attributes.end() || it->second.cols() != a.cols() || it->second.rows() != m.V.rows())
        return invalidArgument("mergeMeshes: part " + std::to_string(p) + ": attribute " + name + " differs");
    }
    primitives &= m.face_primitive.size() == size_t(m.numFaces());
    vertices += m.V.rows();
  }
  out.V.resize(vertices, 3);
  if (uv) out.UV.resize(vertices, 2);
  for (auto const& [name, a] : parts[0].attributes) out.attributes[name].resize(vertices, a.cols());
  out.F.resize(num_faces, 3);
  std::vector<char> used(size_t(std::max(0, num_faces)), 0);
  if (primitives) out.face_primitive.assign(size_t(std::max(0, num_faces)), 0);
  Eigen::Index base = 0;
  for (size_t p = 0; p < parts.size(); ++p) {
    Mesh const& m = parts[p];
    out.V.middleRows(base, m.V.rows()) = m.V;
    if (uv) out.UV.middleRows(base, m.V.rows()) = m.UV;
    for (auto const& [name, a] : m.attributes) out.attributes[name].middleRows(base, m.V.rows()) = a;
    for (size_t i = 0; i < faces[p].size(); ++i) {
      int const f = faces[p][i];
      if (f < 0 || f >= num_faces || used[size_t(f)]) return invalidArgument("mergeMeshes: face " + std::to_string(f) + " out of range or given twice");
      used[size_t(f)] = 1;
      for (int k = 0; k < 3; ++k) out.F(f, k) = m.F(Eigen::Index(i), k) + static_cast<int>(base);
      if (primitives) out.face_primitive[size_t(f)] = m.face_primitive[i];
    }
    base += m.V.rows();
  }
  if (std::find(used.begin(), used.end(), 0) != used.end()) return invalidArgument("mergeMeshes: some faces are in no part");
  return out;
}

}  // namespace sigparam
