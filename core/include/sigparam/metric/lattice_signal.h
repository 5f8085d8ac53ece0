// A signal that answers at the subvertices of the tensors' lattice from the values the tensors
// sampled there (LatticeSamples, TensorOptions::keep_samples), and asks the signal it wraps
// everywhere else. A point is a lattice subvertex of its face when its barycentric coordinates are
// (N − a − b, a, b) / N for integers a, b (to 1e-9). The answer is the sample the tensors took at
// that surface point, which for a subvertex on an edge or vertex shared by position was taken on
// one of the faces that share it. So the wrapped signal must be continuous across the faces that
// share a position (a shot signal is: its line depends on the position and the welded normal);
// then the value differs from the wrapped signal's at most in the last bits. A vertex attribute
// split at hard edges or a texture across its seams is not: there a face would get its
// neighbour's value.
#pragma once

#include <memory>

#include "sigparam/metric/face_tensors.h"
#include "sigparam/signal/signal.h"

namespace sigparam {

// base and samples must outlive the result; samples must be base's (same mesh, same channels).
std::unique_ptr<Signal> makeLatticeSignal(Signal const& base, LatticeSamples const& samples);

}  // namespace sigparam
