// Conversion between the core's Progress (sigparam/util/progress.h) and the wire message
// sigparam.v1.Progress, shared by the server and the client SDK.
#pragma once

#include "sigparam/util/progress.h"
#include "sigparam/v1/sigparam.pb.h"

namespace sigparam::wire {

void toProto(Progress const& p, v1::Progress* out);
Progress fromProto(v1::Progress const& p);

}  // namespace sigparam::wire
