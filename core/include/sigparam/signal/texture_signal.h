// Signals read from a glTF material's textures (docs/FORMAT.md §5, "Textured sources") at points of
// a loaded mesh: the base colour glTF defines (baseColorFactor × baseColorTexture × COLOR_0), the
// emission (emissiveFactor × emissiveTexture × KHR_materials_emissive_strength) and the packed
// occlusion / roughness / metallic of the metallic-roughness model.
#pragma once

#include <cstdint>
#include <memory>

#include "sigparam/mesh/gltf_io.h"
#include "sigparam/signal/signal.h"
#include "sigparam/signal/signal_spec.h"
#include "sigparam/util/status.h"

namespace sigparam {

// The linear base colour (r, g, b) at points of `mesh` (face, barycentric): per face, its
// primitive's material (LoadedMesh::primitives, face_primitive; none: the glTF default, factor 1,
// no texture) gives baseColorFactor.rgb × texture.rgb × COLOR_0.rgb (each factor 1 when absent),
// where the texture is baseColorTexture's image (PNG or JPEG: mesh.images, loaded with
// GltfLoadOptions::load_images) sampled at the point's TEXCOORD_0 (interpolated) after its
// KHR_texture_transform (not again where the loader already applied it: a quantized TEXCOORD_0),
// bilinearly (texel centres at ((i + 0.5)/W, (j + 0.5)/H), docs/FORMAT.md §3) with the sampler's
// wrapS / wrapT (REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT; REPEAT without a sampler), each texel
// sRGB-decoded first. Alpha is ignored. Only the materials some primitive uses are read; each image
// is decoded once and kept as float RGB (12 B per texel). The values copy what they need: mesh need
// not outlive them. INVALID_ARGUMENT naming the material and texture: a texCoord other than 0, a
// texture without a PNG or JPEG source, an image that does not decode, malformed indices or
// numbers, textures but no TEXCOORD_0; RESOURCE_EXHAUSTED when the decoded images together exceed
// max_pixels (default 64 Mpx, 768 MiB).
inline constexpr int64_t kMaxSourceTexturePixels = int64_t(8192) * 8192;
Result<std::shared_ptr<SurfaceValues const>> makeBaseColorValues(LoadedMesh const& mesh,
                                                                 int64_t max_pixels = kMaxSourceTexturePixels);

// The values of any signal read from a material (SignalSpec::fromMaterial), sampled as above:
//  - basecolor: as makeBaseColorValues;
//  - emissive: emissiveFactor × KHR_materials_emissive_strength × emissiveTexture.rgb (sRGB-decoded),
//    linear; black without a material or factor (glTF's default);
//  - orm: R = 1 + strength · (occlusionTexture.r − 1) (1 without the texture), G = roughnessFactor ·
//    metallicRoughnessTexture.g, B = metallicFactor · metallicRoughnessTexture.b (factors 1 when
//    absent; both textures linear, each with its own transform and sampler);
//  - normalmap (kNormal with normal_map): m = normalize((2·normalTexture.rgb − 1)·(scale, scale, 1))
//    (linear; (0, 0, 1) without one), in object space through the mesh's frame at the point
//    (mesh/tangents.h renderedFrame of its own NORMAL and TANGENT, or of withTangentFrames when it
//    has no TANGENT); INVALID_ARGUMENT when no material has a normalTexture;
//  - texture:INDEX: textures[INDEX].rgb at TEXCOORD_0 as stored (no sRGB decoding, no factor, no
//    COLOR_0, every face whatever its material), with that texture's sampler.
// Errors as makeBaseColorValues; INVALID_ARGUMENT for a spec not read from a material.
Result<std::shared_ptr<SurfaceValues const>> makeMaterialValues(LoadedMesh const& mesh, SignalSpec const& spec,
                                                                int64_t max_pixels = kMaxSourceTexturePixels);

// The signal of `values` at the points of the mesh they are given on (a target's own texture:
// evaluate(face, bary) = values.at(face, bary)), encoded as `encoding`.
std::unique_ptr<Signal> makeSurfaceSignal(std::shared_ptr<SurfaceValues const> values, SignalEncoding encoding);

}  // namespace sigparam
