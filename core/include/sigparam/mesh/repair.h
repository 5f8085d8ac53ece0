// Validation and repair of triangle meshes loaded from untrusted files.
//
// Topology is judged on the position-welded mesh (topology.h, docs/FORMAT.md §1): vertices with
// bit-identical positions are one surface point. Repair never merges Mesh vertices (UV seams stay),
// drops degenerate faces and splits non-manifold configurations so that faceAdjacency() afterwards
// reports no non-manifold edge and every welded vertex has a single fan of faces.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct LoadedMesh;  // gltf_io.h

struct RepairOptions {
  // Faces with area < zero_area_tolerance * diag² are dropped (diag = bounding-box diagonal).
  // Faces with a repeated vertex (by index or by welded position) are always dropped. Default 1e-14.
  double zero_area_tolerance = 1e-14;
  // Drop a face whose three welded vertices are those of an earlier face (any order). Default true.
  bool drop_duplicate_faces = true;
  // Split non-manifold edges (> 2 faces) and non-manifold vertices (> 1 fan) apart. Default true.
  // The copies of a split vertex are displaced by a few float32 ulps along its largest coordinate
  // so that they no longer weld by position (otherwise topology.h would see them joined again).
  bool split_non_manifold = true;
  // A mesh left without faces is an error (INVALID_ARGUMENT). Default true.
  bool require_faces = true;
};

struct RepairReport {
  int zero_area_faces = 0;        // dropped: area below tolerance (includes repeated-vertex faces)
  int repeated_vertex_faces = 0;  // of which: a vertex index or welded position repeats
  int duplicate_faces = 0;        // dropped: same welded vertex set as an earlier face
  int non_manifold_edges = 0;     // welded edges with more than two faces before the split
  int non_manifold_vertices = 0;  // welded vertices with more than one fan before the split
  int vertices_added = 0;         // copies created by the split
  int faces_detached = 0;         // faces given private vertices (fallback of the split)
  int welded_vertices = 0;        // distinct positions among referenced vertices (after repair)
  int seam_vertices = 0;          // referenced vertices sharing their position with another one
  int seam_edges = 0;             // interior welded edges whose two faces use different vertices
  int unreferenced_vertices = 0;  // vertices used by no face (kept)
  std::vector<std::string> warnings;  // one human-readable line per kind of repair made
};

// Checks the invariants every loader guarantees: F indices in [0, #V), finite V, UV with 0 or #V
// rows, every attribute with #V rows, face_primitive empty or #F long. INVALID_ARGUMENT naming
// `name` and the first offending face/vertex otherwise.
Status validateMesh(Mesh const& mesh, std::string_view name = "mesh");

// Repairs mesh in place (see the file comment). Vertex attributes, UV and face_primitive follow
// dropped faces and duplicated vertices. Errors: validateMesh() failures, and no face left when
// options.require_faces (INVALID_ARGUMENT).
Result<RepairReport> repairMesh(Mesh& mesh, RepairOptions const& options = {});

// The repair every loader's result gets (loadMeshBytes, for glTF and OFF / OBJ / PLY alike):
// repairMesh(loaded.mesh, options), its report in loaded.repair and its warnings appended to
// loaded.warnings. Errors are repairMesh's, prefixed with "<name>: ".
Status repairLoadedMesh(LoadedMesh& loaded, RepairOptions const& options, std::string_view name);

}  // namespace sigparam
