// Internal: what the glTF reader takes from the node hierarchy (docs/FORMAT.md §1): the world
// matrix of every mesh instance of the default scene, and the hierarchy itself (GltfSceneInfo) so
// that a result can be written back into it.
#pragma once

#include <tiny_gltf.h>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gltf_errors.h"
#include "sigparam/mesh/gltf_io.h"

namespace sigparam::gltf {

// One instance of a mesh: the instancing node (-1 without one) and its world matrix.
struct Instance {
  int mesh;
  int node;
  Eigen::Matrix4d world;
};

// The mesh instances of the default scene (scene, else the first; without scenes every root
// node), in file order of the meshes; every mesh once in its own coordinates when no node of the
// scene instances one (with a warning). Errors: missing nodes, a node reached twice, bad transforms.
Status collectInstances(tinygltf::Model const& m, Errors const& e, std::vector<std::string>& warnings,
                        std::vector<Instance>& out);

// obj["extras"] serialized as JSON, "" when absent.
std::string extrasOf(nlohmann::json const& obj);

// The hierarchy of the prevalidated document `root`, for writing it back. Returns "" and fills
// `out`, or the reason it cannot be kept (indices out of range, a node with two parents, a cycle):
// such a hierarchy could not be written as valid glTF.
std::string readSceneInfo(nlohmann::json const& root, GltfSceneInfo& out);

}  // namespace sigparam::gltf
