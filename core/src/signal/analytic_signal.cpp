#include "sigparam/signal/analytic_signal.h"

#include <cassert>

namespace sigparam {

AnalyticSignal::AnalyticSignal(Mesh const& mesh, int channels, Function fn, SignalEncoding encoding)
    : V_(mesh.V), F_(mesh.F), channels_(channels), fn_(std::move(fn)), encoding_(std::move(encoding)) {
  assert(channels_ >= 1);
  assert(fn_);
  if (encoding_.kind.empty()) encoding_.kind = "attribute:_ANALYTIC";
  if (encoding_.lo.empty()) encoding_.lo.assign(static_cast<size_t>(channels_), 0.0);
  if (encoding_.hi.empty()) encoding_.hi.assign(static_cast<size_t>(channels_), 1.0);
  assert(static_cast<int>(encoding_.lo.size()) == channels_);
  assert(static_cast<int>(encoding_.hi.size()) == channels_);
}

Eigen::Vector3d AnalyticSignal::position(SurfacePoint const& p) const {
  assert(p.face >= 0 && p.face < F_.rows());
  return p.bary[0] * V_.row(F_(p.face, 0)).transpose() + p.bary[1] * V_.row(F_(p.face, 1)).transpose() +
         p.bary[2] * V_.row(F_(p.face, 2)).transpose();
}

void AnalyticSignal::evaluate(SurfacePoint const& p, double* out) const { fn_(position(p), out); }

}  // namespace sigparam
