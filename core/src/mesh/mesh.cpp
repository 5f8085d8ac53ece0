#include "sigparam/mesh/mesh.h"

#include <Eigen/Geometry>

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

}  // namespace sigparam
