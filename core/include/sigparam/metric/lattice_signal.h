// A signal that answers at the subvertices of the tensors' lattice from the values the tensors
// sampled there (LatticeSamples, TensorOptions::keep_samples), and asks the signal it wraps
// everywhere else. A point is a lattice subvertex of its face when its barycentric coordinates are
// (N − a − b, a, b) / N for integers a, b (to 1e-9). The answer is the sample the tensors took at
// that surface point, which for a subvertex on a shared edge or vertex was taken from one of the
// faces that share it: the same point up to rounding, so the value may differ from the wrapped
// signal's in the last bits.
#pragma once

#include <memory>

#include "sigparam/metric/face_tensors.h"
#include "sigparam/signal/signal.h"

namespace sigparam {

// base and samples must outlive the result; samples must be base's (same mesh, same channels).
std::unique_ptr<Signal> makeLatticeSignal(Signal const& base, LatticeSamples const& samples);

}  // namespace sigparam
