// asset.extras.signal of a result (docs/FORMAT.md §4): how its texture encodes the signal. The
// writer is what bake() puts into result.glb; the reader is what `sigparam eval` (or any consumer)
// decodes the texture with. One place for both, so that they cannot drift apart.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sigparam/signal/signal.h"
#include "sigparam/signal/signal_spec.h"
#include "sigparam/util/status.h"

namespace sigparam {

// The contents of asset.extras.signal.
struct SignalExtras {
  SignalSpec spec;          // from "kind" (and "name" for an attribute); default normal
  std::vector<double> lo;   // as declared: empty (absent: the kind's default), 1 value (every
  std::vector<double> hi;   // channel) or one value per channel
  std::string texture;      // "texture": URI of the PNG relative to the glTF file; "" when absent
  // "normal_space": "tangent" or "object" (a normal signal); "" when absent, which is object space
  // (results written before tangent-space maps).
  std::string normal_space;
  // "image": index of the glTF image holding the same PNG embedded in the file; -1 when absent.
  int image = -1;
  // "transfer": "srgb" (the values are sRGB-encoded: a colour map, glTF's baseColorTexture) or
  // "linear"; absent is linear.
  bool srgb = false;
  // "max_distance": the shot bound D the bake used (docs/FORMAT.md §5), in the meshes' units, so
  // that an eval against the same source shoots the same way; -1 when absent (the default 5 %).
  double max_distance = -1;
  // "slot": the material slot the texture fills ("base-color", "normal", ... as
  // BakeOptions::material_slot; "none"); "" when absent.
  std::string slot;
  // "atlas_per": "material" when every material of the result has an atlas and a texture of its
  // own (BakeOptions::atlas_per): each primitive's texture is the one its material's `slot` names,
  // and `texture` / `image` are absent. "" when absent (one atlas, "scene").
  std::string atlas_per;
};

// Where and how a result stores its texture, as written into asset.extras.signal.
struct SignalStorage {
  std::string texture;       // "texture", omitted when empty
  std::string normal_space;  // "normal_space", omitted when empty
  int image = -1;            // "image", omitted when < 0
  double max_distance = -1;  // "max_distance", omitted when < 0
  std::string slot;          // "slot", omitted when empty
  std::string atlas_per;     // "atlas_per", omitted when empty
};

// The JSON of asset.extras for a result: {"signal": {"kind", "lo", "hi", "transfer", "texture",
// "normal_space", "image", "max_distance", "slot", "atlas_per"}} with one lo and one hi per channel of `encoding`, "transfer": "srgb"
// when encoding.srgb (docs/FORMAT.md §4).
std::string writeSignalExtras(SignalSpec const& spec, SignalEncoding const& encoding,
                              SignalStorage const& storage);

// Reads asset.extras.signal from the JSON text of asset.extras ("" = no extras). std::nullopt when
// there is no "signal" member. INVALID_ARGUMENT naming the member for a malformed one (not an
// object, unknown kind, lo/hi not numbers, texture not a string, normal_space not "tangent" or
// "object" or given for another kind than normal, image not an integer >= 0, slot not a slot name,
// atlas_per not "scene" or "material", "material" without a slot).
// map non-empty: the entry of asset.extras.maps (a result of several maps, BakeOptions::maps) whose
// kind string is `map` ("basecolor", "attribute:_AO") instead; INVALID_ARGUMENT listing the maps
// when there is none of that kind, or no asset.extras.maps.
Result<std::optional<SignalExtras>> readSignalExtras(std::string_view asset_extras_json, std::string_view map = {});

// The encoding to decode a `channels`-channel texture of `spec` with: the declared lo/hi of
// `extras` where given (one value for all channels, or one per channel), else the kind's defaults
// (defaultEncoding), sRGB when extras.srgb. INVALID_ARGUMENT when a declared range has another channel count or hi == lo.
Result<SignalEncoding> declaredEncoding(SignalExtras const& extras, SignalSpec const& spec,
                                        int channels);

}  // namespace sigparam
