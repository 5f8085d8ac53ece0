// Triangle mesh with per-vertex attributes: the one mesh type of sigparam's core.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <string>
#include <vector>

#include "sigparam/util/status.h"

namespace sigparam {

using MatrixX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using MatrixX2d = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
using MatrixX3i = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct Mesh {
  MatrixX3d V;   // #V by 3 positions (after node transforms when loaded from a scene)
  MatrixX3i F;   // #F by 3 vertex indices, counter-clockwise
  MatrixX2d UV;  // #V by 2 TEXCOORD_0 (glTF convention, v down) or 0 rows when absent
  // Other per-vertex attributes by glTF name ("NORMAL", "COLOR_0", "_SIGNAL", ...): #V by k each.
  std::map<std::string, Eigen::MatrixXd> attributes;
  // Per face: index of the source primitive it came from (0 when not loaded from glTF).
  std::vector<int> face_primitive;

  int numVertices() const { return static_cast<int>(V.rows()); }
  int numFaces() const { return static_cast<int>(F.rows()); }
  bool hasUV() const { return UV.rows() == V.rows() && V.rows() > 0; }
  bool hasAttribute(std::string const& name) const { return attributes.count(name) != 0; }
};

// 3-D area of face f.
double faceArea(Mesh const& mesh, int f);
// Sum of face areas.
double surfaceArea(Mesh const& mesh);
// Diagonal of the axis-aligned bounding box of the vertices (0 for an empty mesh).
double boundingBoxDiagonal(Mesh const& mesh);

// The faces `faces` of `mesh` (valid indices), in that order, as a mesh of their own: the vertices
// they use in order of first use, every attribute and the UVs of those vertices, each face's
// face_primitive (when the mesh has one per face). *vertex_of, when given, receives for each new
// vertex its index in `mesh`. Face i keeps its corner order, so a barycentric point of face i is
// the same point of faces[i].
Mesh subMesh(Mesh const& mesh, std::vector<int> const& faces, std::vector<int>* vertex_of = nullptr);

// The inverse: parts[p]'s face i becomes face faces[p][i] of one mesh of `num_faces` faces (every
// index used exactly once), its vertices appended part after part. The parts must have the same
// attributes (names and columns) and all or none UVs, and face_primitive is kept when every part
// has one per face. INVALID_ARGUMENT otherwise.
Result<Mesh> mergeMeshes(std::vector<Mesh> const& parts, std::vector<std::vector<int>> const& faces, int num_faces);

}  // namespace sigparam
