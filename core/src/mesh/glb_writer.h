// Internal: GLB writing (docs/FORMAT.md §2). GlbBuilder accumulates the BIN chunk, buffer views and
// accessors of the primitives written, then assembles the file with the asset, the optional
// material and the buffer; writeGlb (one node) and writeGlbWithScene (gltf_scene_write.cpp, the
// input's hierarchy) both use it.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "sigparam/mesh/gltf_io.h"

namespace sigparam::gltf {

using nlohmann::json;

// The checks every GLB write starts with; parses options.asset_extras_json into `extras`.
Status checkWrite(Mesh const& mesh, GltfWriteOptions const& options, json& extras);

class GlbBuilder {
 public:
  // Appends the vertex streams and indices of `mesh` (all its vertices, its faces in order) and
  // returns the primitive's JSON (attributes, indices, mode). A caller may set its "material" to
  // the index of its input material (GltfWriteOptions::input_materials): finish() maps it.
  Result<json> addPrimitive(Mesh const& mesh);

  // The GLB of `doc` (its meshes, nodes, scenes and scene already set) with the asset, the
  // materials (GltfWriteOptions::material and input_materials) and the buffers added.
  Result<std::string> finish(json doc, json const& extras, GltfWriteOptions const& options);

 private:
  template <typename T>
  void appendRaw(T v);
  void pad4() { bin_.append((4 - bin_.size() % 4) % 4, '\0'); }

  std::string bin_;
  json views_ = json::array();
  json accessors_ = json::array();
};

// `mesh` as one primitive of one mesh in one node of one scene, with the kept form of input material
// `input_material` (GltfWriteOptions::input_materials; -1: the default material).
Result<std::string> writeSingleNode(Mesh const& mesh, json const& extras, GltfWriteOptions const& options,
                                    int input_material = -1);

}  // namespace sigparam::gltf
