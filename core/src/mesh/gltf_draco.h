// Internal: KHR_draco_mesh_compression (docs/FORMAT.md §1). A compressed primitive names, in its
// extension, a buffer view holding a Draco bitstream and the Draco attribute id of each of its
// attributes; its accessors declare type, component type and count but usually have no buffer view.
// The bitstream is decoded with Draco (libdraco-dev) into buffers of their own, in each accessor's
// declared type, and the primitive is pointed at new accessors over them (and at uint32 indices),
// before any accessor is read, so that the rest of the reader sees a plain primitive. tinygltf
// requires a buffer view for every indices accessor: the pre-pass takes the indices of compressed
// primitives out of the document it gives tinygltf.
#pragma once

#include <tiny_gltf.h>

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "gltf_document.h"
#include "gltf_errors.h"
#include "sigparam/mesh/gltf_io.h"

namespace sigparam::gltf {

// One attribute wanted from a bitstream: its Draco unique id and the accessor's layout.
struct DracoRequest {
  uint32_t id = 0;
  int component_type = 0;  // TINYGLTF_COMPONENT_TYPE_*
  int components = 0;      // 1 to 4
};

// What a bitstream decoded to: the point count, 3 indices per face, and per request its values
// (points × components, in the requested component type, little-endian as in a glTF buffer).
struct DracoDecoded {
  uint32_t points = 0;
  std::vector<uint32_t> indices;
  std::vector<std::vector<unsigned char>> attributes;
};

// The most a bitstream may declare, checked in its header before Draco allocates anything (Draco
// sizes its connectivity tables by the header's counts: 20 bytes could ask for gigabytes).
struct DracoLimits {
  uint64_t faces = 0;   // triangles
  uint64_t points = 0;  // vertices
};

// What the header of a Draco mesh bitstream declares (the Draco bitstream specification, versions
// 1.x to 2.2; metadata skipped): "" when it declares at most limits.faces triangles (and edgebreaker
// symbols) and at most limits.points + 3 · limits.faces vertices (edgebreaker's split vertices
// included), else why not (also for a header that cannot be read, or not a triangular mesh's).
std::string dracoHeaderProblem(std::string_view bitstream, DracoLimits const& limits);

// Decodes a Draco mesh bitstream. False with the reason in `why` when its header fails
// dracoHeaderProblem, it is not a mesh Draco decodes, an id names no attribute of it, or a value
// cannot be given the requested type.
bool decodeDraco(std::string_view bitstream, std::vector<DracoRequest> const& requests, DracoLimits const& limits,
                 DracoDecoded& out, std::string& why);

// A compressed primitive of the document.
struct DracoPrimitive {
  int mesh = -1, primitive = -1;
  int view = -1;                        // the bitstream's buffer view
  std::map<std::string, uint32_t> ids;  // attribute name -> Draco unique id
  int indices = -1;                     // the declared indices accessor, -1 when absent
};

// The compressed triangle primitives of the prevalidated document, checked (bufferView and ids
// integers, every id'd attribute one of the primitive's); their "indices" are removed from `root`
// (the document tinygltf will parse).
Status readDracoPrimitives(json& root, Errors const& e, std::vector<DracoPrimitive>& out);

// Decodes every compressed primitive of `model` (its buffers loaded). The declared counts are held
// to the loader's limits first (RESOURCE_EXHAUSTED); INVALID_ARGUMENT "mesh M primitive P:
// KHR_draco_mesh_compression bufferView V: <reason>" for a bitstream outside its buffer, one that
// does not decode, or one whose point or face count is not the accessors'.
Status decodeDracoPrimitives(std::vector<DracoPrimitive> const& prims, GltfLoadOptions const& o,
                             tinygltf::Model& model, Errors const& e);

}  // namespace sigparam::gltf
