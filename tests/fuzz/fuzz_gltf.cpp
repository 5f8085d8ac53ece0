// libFuzzer target: loadMeshBytes of a glTF (GLB or glTF JSON: loadGltf, then the loader's repair)
// on arbitrary bytes, then a second repair and write/read round trips (one node, and the input's
// node hierarchy) of whatever loaded. Any crash, leak, sanitizer report or broken invariant is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "sigparam/mesh/gltf_io.h"
#include "sigparam/mesh/mesh_io.h"
#include "sigparam/mesh/repair.h"
#include "sigparam/mesh/topology.h"

extern "C" int LLVMFuzzerTestOneInput(uint8_t const* data, size_t size) {
  using namespace sigparam;
  std::string_view const bytes(reinterpret_cast<char const*>(data), size);
  MeshLoadOptions options;
  options.gltf.max_faces = 200'000;  // keep single inputs fast
  options.gltf.max_vertices = 600'000;
  options.gltf.load_images = (size % 2) == 0;  // exercise both image paths
  Result<LoadedMesh> r = loadMeshBytes(bytes, "fuzz.glb", options);
  if (!r.isOk()) {
    StatusCode const c = r.status().code();
    if (c != StatusCode::kInvalidArgument && c != StatusCode::kResourceExhausted) std::abort();
    return 0;
  }
  Mesh& m = r->mesh;
  // Loader invariants.
  if (!validateMesh(m, "fuzz").isOk()) std::abort();
  if (m.numFaces() == 0) std::abort();
  if (static_cast<int>(m.face_primitive.size()) != m.numFaces()) std::abort();
  for (int p : m.face_primitive)
    if (p < 0 || p >= static_cast<int>(r->primitives.size())) std::abort();
  // Repaired meshes are manifold on the welded topology.
  if (faceAdjacency(m).non_manifold_edges != 0) std::abort();
  // A second repair pass keeps the mesh valid and manifold (it may only fail for lack of faces).
  Result<RepairReport> again = repairMesh(m);
  if (!again.isOk()) {
    if (again.status().code() != StatusCode::kInvalidArgument) std::abort();
    return 0;
  }
  if (faceAdjacency(m).non_manifold_edges != 0) std::abort();
  // Whatever loaded can be written and read back.
  Result<std::string> glb = writeGlb(m);
  if (glb.isOk()) {
    Result<LoadedMesh> back = loadGltf(*glb, "back.glb");
    if (!back.isOk() || back->mesh.numFaces() != m.numFaces()) std::abort();
  }
  // ... also into the node hierarchy it came from (one node when that cannot be written), every
  // face in some primitive of the output.
  Result<std::string> scene = writeGlbWithScene(m, *r);
  if (scene.isOk()) {
    Result<LoadedMesh> back = loadGltf(*scene, "scene.glb");
    if (!back.isOk() || back->mesh.numFaces() != m.numFaces()) std::abort();
  }
  return 0;
}
