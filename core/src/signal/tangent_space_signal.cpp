// The tangent-space view of a normal signal (signal/tangent_space_signal.h).
#include "sigparam/signal/tangent_space_signal.h"

#include <algorithm>
#include <cassert>

#include "sigparam/mesh/tangents.h"
#include "sigparam/util/parallel.h"

namespace sigparam {
namespace {

class TangentSpaceSignal final : public Signal {
 public:
  TangentSpaceSignal(Signal const& object, Mesh const& framed, int threads)
      : object_(object), frames_(framed), threads_(threads) {
    assert(object.channels() == 3);
  }
  int channels() const override { return 3; }
  void evaluate(SurfacePoint const& p, double* out) const override {
    double n[3];
    object_.evaluate(p, n);
    toTangent(p, n, out);
  }
  void evaluateMany(std::vector<SurfacePoint> const& points, Eigen::MatrixXd& out) const override {
    Eigen::MatrixXd object;
    object_.evaluateMany(points, object);
    out.resize(Eigen::Index(points.size()), 3);
    constexpr int64_t kChunk = 4096;
    int64_t const count = static_cast<int64_t>(points.size()), chunks = (count + kChunk - 1) / kChunk;
    (void)parallelFor(chunks, threads_, [&](int64_t c) {
      for (int64_t i = c * kChunk, e = std::min(count, i + kChunk); i < e; ++i) {
        double const n[3] = {object(Eigen::Index(i), 0), object(Eigen::Index(i), 1), object(Eigen::Index(i), 2)};
        double m[3];
        toTangent(points[size_t(i)], n, m);
        for (int k = 0; k < 3; ++k) out(Eigen::Index(i), k) = m[k];
      }
    });
  }
  SignalEncoding encoding() const override { return object_.encoding(); }

 private:
  void toTangent(SurfacePoint const& p, double const* n, double* out) const {
    Eigen::Vector3d const m =
        objectToTangent(renderedFrame(frames_, p.face, p.bary), Eigen::Vector3d(n[0], n[1], n[2]).normalized());
    for (int k = 0; k < 3; ++k) out[k] = m[k];
  }
  Signal const& object_;
  FrameSource frames_;  // framed's faces, NORMAL and TANGENT
  int threads_;
};

}  // namespace

std::unique_ptr<Signal> makeTangentSpaceSignal(Signal const& object_normals, Mesh const& framed, int threads) {
  return std::make_unique<TangentSpaceSignal>(object_normals, framed, threads);
}

}  // namespace sigparam
