// Which signal to bake: "normal", "color", "basecolor", "emissive", "orm" or "attribute:NAME"
// (docs/FORMAT.md §4), and how the
// choice is checked against the mesh that carries the signal.
#pragma once

#include <string>
#include <string_view>

#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"
#include "sigparam/util/status.h"

namespace sigparam {

enum class SignalKind {
  kNormal,     // unit object-space normal, 3 channels, lo −1 hi 1
  kColor,      // linear r, g, b of COLOR_0 (alpha ignored), 3 channels, lo 0 hi 1
  kAttribute,  // every component of a named vertex attribute, lo 0 hi 1
  kBaseColor,  // glTF's base colour, baseColorFactor × baseColorTexture × COLOR_0, linear r, g, b,
               // 3 channels, lo 0 hi 1: read from the material (signal/texture_signal.h), not a
               // vertex attribute
  kEmissive,   // glTF's emission, linear r, g, b, 3 channels, lo 0 hi 1, from the material
  kOrm,        // occlusion, roughness, metallic, 3 channels, lo 0 hi 1, from the material
  kTexture,    // the r, g, b of one texture of the glTF file (textures[index]) as stored, at TEXCOORD_0,
               // 3 channels, lo 0 hi 1
};

struct SignalSpec {
  SignalKind kind = SignalKind::kNormal;  // default: normal
  std::string attribute;                  // kAttribute only: the vertex attribute's name (non-empty)
  int texture = -1;                       // kTexture only: the index into the file's textures (>= 0)
  // kNormal only: the normal a renderer shades with, the material's tangent-space normalTexture
  // turned into object space through the mesh's tangent frames ("normalmap"; texture_signal.h),
  // instead of the interpolated vertex normal.
  bool normal_map = false;

  // "normal", "normalmap", "color", "basecolor", "emissive", "orm", "texture:INDEX" or
  // "attribute:NAME".
  std::string kindString() const;
  // Read from a glTF material's textures (texture_signal.h) rather than from vertex attributes.
  bool fromMaterial() const {
    return kind == SignalKind::kBaseColor || kind == SignalKind::kEmissive || kind == SignalKind::kOrm ||
           kind == SignalKind::kTexture || (kind == SignalKind::kNormal && normal_map);
  }
};

// Maximum number of channels a signal may have: a texture stores at most R, G, B, A (docs/FORMAT.md §2).
inline constexpr int kMaxSignalChannels = 4;

// Parses kind = "normal" | "color" | "attribute:NAME", or kind = "attribute" with the name given
// separately in `name` (as in asset.extras.signal {"kind": "attribute", "name": "_SIGNAL"}). When both
// carry a name they must agree; for "normal" and "color" name must be empty.
// INVALID_ARGUMENT with the reason for an unknown kind or a missing / conflicting name.
Result<SignalSpec> parseSignalSpec(std::string_view kind, std::string_view name = {});

// Checks that `mesh` can supply the signal and returns its channel count: NORMAL is optional for
// kNormal (normals are computed from positions when absent) but must be #V by 3 when present;
// kColor needs COLOR_0 with 3 or 4 columns; kAttribute needs the named attribute with 1..4 columns;
// the kinds read from a material are not vertex attributes (INVALID_ARGUMENT: texture_signal.h
// reads them).
// The attribute's values must be finite. mesh_label names the mesh in messages (for example
// "high-resolution mesh" or "target mesh"). INVALID_ARGUMENT naming the attribute and the mesh.
Result<int> checkSignalSource(SignalSpec const& spec, Mesh const& mesh, std::string_view mesh_label);

// The default encoding of docs/FORMAT.md §4 for a signal of `channels` channels: normal lo −1 hi 1, color
// and attribute lo 0 hi 1, in every channel; kind as kindString().
SignalEncoding defaultEncoding(SignalSpec const& spec, int channels);

}  // namespace sigparam
