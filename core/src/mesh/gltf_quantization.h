// Internal: KHR_mesh_quantization (docs/FORMAT.md §1). With it, POSITION and TEXCOORD_0 may be
// 8- or 16-bit integers (signed or not, normalized or not) and NORMAL normalized signed 8- or 16-bit
// integers (gltf_accessors' specFor). gltfpack puts the dequantization of positions into the node
// transforms, which the reader applies anyway, and that of texture coordinates into the
// KHR_texture_transform of the material's textures: texcoordDequantization finds it (applied to an
// integer TEXCOORD_0 of a file that uses KHR_mesh_quantization only).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "gltf_document.h"
#include "gltf_errors.h"

namespace sigparam::gltf {

// The document declares KHR_mesh_quantization (extensionsUsed or extensionsRequired).
bool usesMeshQuantization(json const& root);

// The KHR_texture_transform of TEXCOORD_0 in material `material` of the prevalidated document
// (identity when the material has none, or when material is -1): the 3×3 matrix T·R·S of the
// extension (offset, rotation, scale), taken from the first of the material's textures (base
// colour, metallic-roughness, normal, occlusion, emissive) that samples TEXCOORD_0 and has one; a
// warning when the others that do disagree with it. INVALID_ARGUMENT for a transform that is not
// numbers, or not finite; `ctx` ("mesh M primitive P") starts the messages.
Status texcoordDequantization(json const& root, int material, std::string const& ctx, Errors const& e,
                              std::vector<std::string>& warnings, Eigen::Matrix3d& out);

}  // namespace sigparam::gltf
