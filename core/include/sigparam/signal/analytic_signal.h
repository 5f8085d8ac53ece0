// A signal given by a function of the 3-D position: for tests and analytic checks.
#pragma once

#include <Eigen/Core>
#include <functional>

#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"

namespace sigparam {

// evaluate(face, bary) = fn(p) with p = Σ_i bary_i · V(F(face, i)) (bary may lie slightly outside the
// triangle: p is the same affine combination). fn writes `channels` values into out and must be safe
// to call from several threads at once. The signal keeps copies of V and F.
class AnalyticSignal final : public Signal {
 public:
  using Function = std::function<void(Eigen::Vector3d const& p, double* out)>;

  // Preconditions (asserted): channels >= 1, encoding.lo/hi empty or of size channels. An empty lo/hi
  // is filled with lo = 0, hi = 1; an empty kind becomes "attribute:_ANALYTIC".
  AnalyticSignal(Mesh const& mesh, int channels, Function fn, SignalEncoding encoding = {});

  int channels() const override { return channels_; }
  void evaluate(SurfacePoint const& p, double* out) const override;
  SignalEncoding encoding() const override { return encoding_; }

  // The 3-D point of p on the mesh.
  Eigen::Vector3d position(SurfacePoint const& p) const;

 private:
  MatrixX3d V_;
  MatrixX3i F_;
  int channels_;
  Function fn_;
  SignalEncoding encoding_;
};

}  // namespace sigparam
