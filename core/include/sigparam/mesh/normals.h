// Per-vertex normals computed from positions on the position-welded mesh (docs/FORMAT.md §1, §5).
#pragma once

#include <vector>

#include "sigparam/mesh/mesh.h"

namespace sigparam {

// Area-weighted vertex normals (docs/FORMAT.md §5): the face normals (b − a) × (c − a), whose
// length is twice the face's area, are summed at each vertex of the position-welded mesh and the sum
// is normalized. Every copy of a welded vertex gets the same normal; a vertex whose sum is zero (for
// example one used only by degenerate faces, or an unused vertex) gets the zero vector.
// weld: the result of weldByPosition(mesh), or empty to compute it here.
// Returns #V by 3.
MatrixX3d areaWeightedVertexNormals(Mesh const& mesh, std::vector<int> const& weld = {});

// Angle-weighted vertex normals (Thürmer & Wüthrich 1998; the rule the NORMAL of the files in
// the bundled models in tests/data follow, docs/FORMAT.md §5): the unit normal of each non-degenerate face, weighted by the
// face's corner angle at the vertex, summed at each vertex of the position-welded mesh, normalized.
// Zero where the sum is zero. weld as above. Returns #V by 3.
MatrixX3d angleWeightedVertexNormals(Mesh const& mesh, std::vector<int> const& weld = {});

}  // namespace sigparam
