// A normal signal seen in the tangent frame a renderer rebuilds (docs/FORMAT.md §4, normal space
// "tangent"): what a tangent-space normal map stores.
#pragma once

#include <memory>

#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"

namespace sigparam {

// The 3-channel signal objectToTangent(renderedFrame(framed, face, bary), n) (mesh/tangents.h),
// n = object_normals at the same point: the unit tangent-space normal that a renderer decoding with
// framed's NORMAL and TANGENT turns back into n. `framed` has the faces of the mesh object_normals
// is defined on (withTangentFrames keeps them); both must outlive the returned signal. Its
// encoding is object_normals' (normal, lo −1, hi 1). evaluateMany turns the points into tangent
// space on `threads` threads (0: all cores; the values do not depend on it).
std::unique_ptr<Signal> makeTangentSpaceSignal(Signal const& object_normals, Mesh const& framed, int threads = 1);

}  // namespace sigparam
