// glTF 2.0 (.gltf JSON or .glb binary) reading and GLB writing, following shared/FORMAT.md §1.
//
// Reading works on bytes in memory. Every accessor, buffer view, buffer, index and GLB chunk is
// checked against the given bytes before any data is read; errors are INVALID_ARGUMENT with a
// message "<name>: mesh M primitive P: <what> accessor A: <reason>" (or RESOURCE_EXHAUSTED for the
// size limits). External files are never opened unless GltfLoadOptions::base_dir is set.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/mesh/repair.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct GltfLoadOptions {
  // Directory that relative external URIs (buffers, images) are resolved in. Default "" = every
  // URI that is not a data: URI is refused. Absolute URIs, URIs with a scheme and ".." segments
  // are always refused.
  std::string base_dir;
  // Bring positions (and normals, with the inverse transpose) into world coordinates through the
  // node hierarchy of the scene; a mesh instanced by several nodes contributes once per instance.
  // false: every mesh once, in its own coordinates. Default true.
  bool apply_node_transforms = true;
  // Limits on the loaded surface (counted before any allocation): RESOURCE_EXHAUSTED beyond them.
  int max_faces = 2'000'000;     // default 2,000,000 triangles
  int max_vertices = 6'000'000;  // default 6,000,000 vertices
  // Return the raw (undecoded) bytes of the images in LoadedMesh::images. Default false: images are
  // listed by URI only and never read. Images are never decoded.
  bool load_images = false;
  // Run repairMesh() on the result (warnings go to LoadedMesh::warnings). Default true.
  bool repair = true;
  RepairOptions repair_options;  // default RepairOptions{}
};

// Where a block of faces came from: one entry per primitive instance, in load order.
struct GltfPrimitiveSource {
  int mesh = -1;       // index in the file's meshes
  int primitive = -1;  // index in that mesh's primitives
  int node = -1;       // instancing node, -1 when loaded without node transforms
  int material = -1;   // the primitive's material or -1
  int mode = 4;        // 4 triangles, 5 strip, 6 fan
  Eigen::Matrix4d world = Eigen::Matrix4d::Identity();  // transform applied to the positions
};

struct GltfImageInfo {
  std::string uri;        // "" for an image stored in a buffer view
  std::string mime_type;  // as declared ("" when absent)
  std::string bytes;      // encoded bytes when GltfLoadOptions::load_images, else empty
};

struct LoadedMesh {
  // The one surface. face_primitive[f] indexes `primitives`.
  Mesh mesh;
  std::vector<std::string> warnings;  // everything ignored or repaired, human readable
  RepairReport repair;                // counts of the repairs made (zero when not repaired)
  std::vector<GltfPrimitiveSource> primitives;
  std::string asset_extras_json;      // asset.extras serialized as JSON, "" when absent
  std::string generator;              // asset.generator, "" when absent
  std::vector<GltfImageInfo> images;  // the file's images, in order
};

// Loads a .gltf (JSON text) or .glb (detected by the magic "glTF") from memory. `name` is used in
// messages only. Triangle primitives (mode 4 or absent, strips 5 and fans 6 converted) of all
// meshes form the surface in file order; points and lines are ignored with a warning. POSITION
// (float VEC3) is required; NORMAL (float VEC3), COLOR_0 (VEC3/VEC4, float or normalized
// ubyte/ushort), TEXCOORD_0 (-> Mesh::UV; float or normalized ubyte/ushort) and attributes whose
// name starts with '_' (any component type, normalized honoured) are kept when every triangle
// primitive has them. Sparse accessors and byteStride are supported.
Result<LoadedMesh> loadGltf(std::string_view bytes, std::string_view name,
                            GltfLoadOptions const& options = {});

struct GltfWriteOptions {
  // JSON object placed in asset.extras (e.g. {"signal": {...}}, shared/FORMAT.md §4).
  // Default "" = no extras. Invalid JSON or a non-object is INVALID_ARGUMENT.
  std::string asset_extras_json;
  // Add a material whose pbrMetallicRoughness.baseColorTexture references texture_uri (or the
  // embedded PNG below) with clamp-to-edge linear sampling. Default false.
  bool material_texture = false;
  std::string texture_uri = "texture.png";  // default "texture.png" (relative to the .glb)
  // When non-empty, these PNG bytes are embedded in the GLB instead of referencing texture_uri.
  std::string embedded_png;  // default empty
  std::string generator = "sigparam";  // asset.generator, default "sigparam"
};

// Writes mesh as a GLB with one mesh, one primitive, one node: POSITION (float32 with min/max),
// NORMAL if present, TEXCOORD_0 if mesh.hasUV(), COLOR_0 and '_' attributes as float32 (1-4
// columns), uint32 indices. Other attribute names are skipped. INVALID_ARGUMENT when the mesh
// fails validateMesh(), has no face, or an attribute has an unsupported column count.
Result<std::string> writeGlb(Mesh const& mesh, GltfWriteOptions const& options = {});

}  // namespace sigparam
