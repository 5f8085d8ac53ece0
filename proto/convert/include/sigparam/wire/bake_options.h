// Conversion between the core's BakeOptions (sigparam/pipeline/bake_types.h) and the wire message
// sigparam.v1.BakeOptions, shared by the server and the client SDK so the two sides cannot drift.
#pragma once

#include "sigparam/pipeline/bake_types.h"
#include "sigparam/v1/sigparam.pb.h"

namespace sigparam::wire {

// Sets every field of `out` from `o` (all fields are sent, so the receiver sees explicit values).
void toProto(BakeOptions const& o, v1::BakeOptions* out);

// The options `o` carries; a field that is not set keeps BakeOptions' default.
BakeOptions fromProto(v1::BakeOptions const& o);

}  // namespace sigparam::wire
