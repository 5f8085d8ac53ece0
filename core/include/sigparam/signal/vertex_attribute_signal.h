// A signal read from a vertex attribute of the target mesh itself, interpolated barycentrically.
#pragma once

#include <memory>

#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"
#include "sigparam/signal/signal_spec.h"
#include "sigparam/util/status.h"

namespace sigparam {

// The signal `spec` of `mesh` at (face, bary) of the same mesh: Σ bary_i · value(F(face, i)).
// normal: NORMAL (or, without NORMAL, angle-weighted vertex normals of the welded mesh), each vertex
// normal renormalized and the interpolated vector renormalized to unit length (zero stays zero), as in
// docs/FORMAT.md §5; color: r, g, b of COLOR_0; attribute: every component.
// Equal to shooting against the mesh itself (makeShotSignal(mesh, mesh, ...)) but without a search.
// The signal keeps a copy of the values and of F; mesh need not outlive it.
// INVALID_ARGUMENT when the mesh lacks the attribute (see checkSignalSource).
Result<std::unique_ptr<Signal>> makeVertexAttributeSignal(Mesh const& mesh, SignalSpec const& spec);

}  // namespace sigparam
