// Per-vertex tangent frames of a result (docs/FORMAT.md §7.1): NORMAL and TANGENT as a glTF renderer
// reads them, and the per-fragment frame it rebuilds from them to decode a tangent-space normal map
// (docs/FORMAT.md §4).
#pragma once

#include <Eigen/Core>

#include "sigparam/mesh/mesh.h"
#include "sigparam/util/status.h"

namespace sigparam {

// `mesh` with a unit NORMAL (#V by 3) and a TANGENT (#V by 4: unit xyz orthogonal to NORMAL, w = ±1)
// on every vertex, computed MikkTSpace-style (docs/FORMAT.md §7.1):
//  - NORMAL: the mesh's own, renormalized, or (absent) angleWeightedVertexNormals, the normals a
//    signal of the mesh's own normals uses (docs/FORMAT.md §5.4); a zero normal becomes the unit normal of the vertex's first
//    non-degenerate face (+z when there is none);
//  - per corner, the face's tangent ∂p/∂u and bitangent −∂p/∂v (glTF's v grows downward, so the
//    bitangent points to decreasing v, up in the image), the tangent projected onto the plane of the
//    vertex normal, normalized and weighted by the corner angle;
//  - per vertex and handedness sign(((n_face × ∂p/∂u) · (−∂p/∂v))): the sum, orthogonalized
//    against NORMAL (Gram-Schmidt) and normalized; w = the handedness. A vertex whose corners have
//    both handedness signs is split: the corners of the second sign get a new vertex (a copy of
//    every attribute, appended after the existing vertices), so faces keep their index and order.
//    UV seams are duplicated vertices already (docs/FORMAT.md §2) and are never averaged across.
//  - faces whose UV triangle is degenerate contribute nothing; a vertex left without tangent gets
//    one orthogonal to its normal (deterministic).
// Both are rounded to float32, as result.glb stores them. Any NORMAL or TANGENT of `mesh` is replaced. INVALID_ARGUMENT when the mesh has no UVs or a NORMAL
// that is not #V by 3.
Result<Mesh> withTangentFrames(Mesh const& mesh);

// Where a renderer rebuilds the tangent frame (docs/FORMAT.md §4).
enum class FrameRule {
  kThreeJs,     // N, T and B = cross(N, T.xyz)·w per vertex, each interpolated and normalized (baked)
  kMikkTSpace,  // the MikkTSpace reference shader: N and T interpolated, not normalized, and
                // B = w·cross(N, T) per pixel (w of the face's first corner)
};

// The frame a renderer rebuilds at a point (face f, barycentric bary) from the vertex NORMAL and
// TANGENT of `mesh`, by `rule` (default three.js's, the one sigparam bakes against). The columns
// are T, B, N (not orthonormal between vertices). Precondition: NORMAL (#V by 3) and TANGENT
// (#V by 4), as withTangentFrames makes them.
Eigen::Matrix3d renderedFrame(Mesh const& mesh, int face, Eigen::Vector3d const& bary,
                              FrameRule rule = FrameRule::kThreeJs);

// The same with the mesh's faces, NORMAL and TANGENT looked up once (per-sample loops): the
// arrays of `mesh`, which must outlive it.
struct FrameSource {
  explicit FrameSource(Mesh const& mesh);
  MatrixX3i const* F;
  Eigen::MatrixXd const* normals;
  Eigen::MatrixXd const* tangents;
};
Eigen::Matrix3d renderedFrame(FrameSource const& frames, int face, Eigen::Vector3d const& bary,
                              FrameRule rule = FrameRule::kThreeJs);

// The unit tangent-space normal m with normalize(frame · m) = n (n unit, object space): the
// normalized frame⁻¹·n. A singular frame gives (0, 0, 1).
Eigen::Vector3d objectToTangent(Eigen::Matrix3d const& frame, Eigen::Vector3d const& n);

// The object-space normal a renderer shades with: normalize(frame · m); zero stays zero.
Eigen::Vector3d tangentToObject(Eigen::Matrix3d const& frame, Eigen::Vector3d const& m);

}  // namespace sigparam
