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
};

// The JSON of asset.extras for a result: {"signal": {"kind", "lo", "hi", "texture"}} with one lo
// and one hi per channel of `encoding`; texture omitted when empty.
std::string writeSignalExtras(SignalSpec const& spec, SignalEncoding const& encoding,
                              std::string const& texture);

// Reads asset.extras.signal from the JSON text of asset.extras ("" = no extras). std::nullopt when
// there is no "signal" member. INVALID_ARGUMENT naming the member for a malformed one (not an
// object, unknown kind, lo/hi not numbers, texture not a string).
Result<std::optional<SignalExtras>> readSignalExtras(std::string_view asset_extras_json);

// The encoding to decode a `channels`-channel texture of `spec` with: the declared lo/hi of
// `extras` where given (one value for all channels, or one per channel), else the kind's defaults
// (defaultEncoding). INVALID_ARGUMENT when a declared range has another channel count or hi == lo.
Result<SignalEncoding> declaredEncoding(SignalExtras const& extras, SignalSpec const& spec,
                                        int channels);

}  // namespace sigparam
