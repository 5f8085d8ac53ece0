// Canonical (isometric) 2-D frame of a face and the unfolding of its edge neighbours into it
// (Tewari, Snyder, Sander, Gortler, Hoppe: "Signal-Specialized Parameterization for Piecewise
// Linear Reconstruction", SGP 2004, §4.4: "local isometric flattening of that face and its three
// neighboring faces").
#pragma once

#include <Eigen/Core>
#include <array>

#include "sigparam/mesh/mesh.h"
#include "sigparam/mesh/topology.h"

namespace sigparam {

// Isometric coordinates of face f: x[0] = (0,0), x[1] = (|p1-p0|, 0), x[2] in the upper half plane,
// where p_i = V(F(f, i)). Every 3-D distance inside the face is preserved.
struct CanonicalFrame {
  std::array<Eigen::Vector2d, 3> x;
  // X = [x1-x0 | x2-x0] (columns): the face's canonical edge matrix.
  Eigen::Matrix2d edge_matrix = Eigen::Matrix2d::Zero();
  // Orthonormal 3-D directions of the canonical axes (axis[0] along p1-p0, axis[1] in the face's
  // plane towards p2): p = p0 + axis[0]*x + axis[1]*y for a point (x, y) of the face.
  std::array<Eigen::Vector3d, 2> axis;
  // For each edge i (opposite corner i, i.e. corners (i+1, i+2)): the neighbour's opposite vertex
  // placed across the shared edge, in this frame, keeping its 3-D distances to both edge ends.
  // Valid when has_neighbour[i].
  std::array<Eigen::Vector2d, 3> unfolded;
  std::array<bool, 3> has_neighbour = {false, false, false};
  // False when the face is degenerate (zero-length first edge or zero height or non-finite
  // coordinates); all other fields are then unspecified.
  bool valid = false;
};

// Canonical coordinates of the triangle (p0, p1, p2); valid == false for a degenerate triangle.
// No neighbours are filled in.
CanonicalFrame canonicalTriangle(Eigen::Vector3d const& p0, Eigen::Vector3d const& p1,
                                 Eigen::Vector3d const& p2);

// Places the 3-D point q into a 2-D frame across the segment (a2, b2), on the side opposite to the
// 2-D point `away`, so that |q' - a2| = |q - a3| and |q' - b2| = |q - b3|, where (a3, b3) is the
// same segment in 3-D (|a3 - b3| = |a2 - b2| > 0 assumed). Used to unfold an edge neighbour's
// opposite vertex (an isometric unfolding of the neighbour triangle).
Eigen::Vector2d unfoldPoint(Eigen::Vector3d const& q, Eigen::Vector3d const& a3,
                            Eigen::Vector3d const& b3, Eigen::Vector2d const& a2,
                            Eigen::Vector2d const& b2, Eigen::Vector2d const& away);

// Canonical frame of face f with its edge neighbours (adj from faceAdjacency on the same mesh)
// unfolded. A neighbour is skipped (has_neighbour false) at a border, a non-manifold edge, or when
// the neighbour's shared edge does not match f's edge by welded position.
// weld: weldByPosition(mesh) (used to match the shared edge's corners).
CanonicalFrame canonicalFrame(Mesh const& mesh, FaceAdjacency const& adj,
                              std::vector<int> const& weld, int f);

}  // namespace sigparam
