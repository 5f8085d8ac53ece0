#include "sigparam/mesh/normals.h"

#include <Eigen/Geometry>
#include <cmath>

#include "sigparam/mesh/topology.h"

namespace sigparam {
namespace {

// Sums per-corner contributions at welded representatives, normalizes, and copies to every vertex.
template <typename CornerWeight>
MatrixX3d accumulateWelded(Mesh const& mesh, std::vector<int> const& weld_in, CornerWeight weight) {
  std::vector<int> const weld = weld_in.empty() ? weldByPosition(mesh) : weld_in;
  int const nv = mesh.numVertices();
  assert(static_cast<int>(weld.size()) == nv);
  MatrixX3d sum = MatrixX3d::Zero(nv, 3);
  for (int f = 0; f < mesh.numFaces(); ++f) {
    Eigen::Vector3d c[3];
    weight(f, c);
    for (int i = 0; i < 3; ++i) sum.row(weld[mesh.F(f, i)]) += c[i].transpose();
  }
  MatrixX3d out(nv, 3);
  for (int v = 0; v < nv; ++v) {
    Eigen::Vector3d s = sum.row(weld[v]).transpose();
    double const len = s.norm();
    if (len > 0 && std::isfinite(len)) {
      out.row(v) = (s / len).transpose();
    } else {
      out.row(v).setZero();
    }
  }
  return out;
}

}  // namespace

MatrixX3d areaWeightedVertexNormals(Mesh const& mesh, std::vector<int> const& weld) {
  return accumulateWelded(mesh, weld, [&](int f, Eigen::Vector3d* c) {
    Eigen::Vector3d const a = mesh.V.row(mesh.F(f, 0)).transpose();
    Eigen::Vector3d const b = mesh.V.row(mesh.F(f, 1)).transpose();
    Eigen::Vector3d const d = mesh.V.row(mesh.F(f, 2)).transpose();
    Eigen::Vector3d const n = (b - a).cross(d - a);
    c[0] = c[1] = c[2] = n;
  });
}

MatrixX3d angleWeightedVertexNormals(Mesh const& mesh, std::vector<int> const& weld) {
  return accumulateWelded(mesh, weld, [&](int f, Eigen::Vector3d* c) {
    Eigen::Vector3d p[3];
    for (int i = 0; i < 3; ++i) p[i] = mesh.V.row(mesh.F(f, i)).transpose();
    Eigen::Vector3d n = (p[1] - p[0]).cross(p[2] - p[0]);
    double const len = n.norm();
    if (!(len > 0) || !std::isfinite(len)) {
      c[0] = c[1] = c[2] = Eigen::Vector3d::Zero();
      return;
    }
    n /= len;
    for (int i = 0; i < 3; ++i) {
      Eigen::Vector3d const e1 = p[(i + 1) % 3] - p[i];
      Eigen::Vector3d const e2 = p[(i + 2) % 3] - p[i];
      double const angle = std::atan2(e1.cross(e2).norm(), e1.dot(e2));  // in [0, pi]
      c[i] = angle * n;
    }
  });
}

}  // namespace sigparam
