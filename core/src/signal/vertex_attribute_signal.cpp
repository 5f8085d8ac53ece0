#include "sigparam/signal/vertex_attribute_signal.h"

#include "vertex_values.h"

namespace sigparam {
namespace {

class VertexAttributeSignal final : public Signal {
 public:
  VertexAttributeSignal(MatrixX3i F, detail::VertexValues values, SignalEncoding encoding)
      : F_(std::move(F)), values_(std::move(values)), encoding_(std::move(encoding)) {}

  int channels() const override { return values_.channels; }
  void evaluate(SurfacePoint const& p, double* out) const override {
    assert(p.face >= 0 && p.face < F_.rows());
    values_.interpolate(F_(p.face, 0), F_(p.face, 1), F_(p.face, 2), p.bary[0], p.bary[1], p.bary[2],
                        out);
  }
  SignalEncoding encoding() const override { return encoding_; }

 private:
  MatrixX3i F_;
  detail::VertexValues values_;
  SignalEncoding encoding_;
};

}  // namespace

Result<std::unique_ptr<Signal>> makeVertexAttributeSignal(Mesh const& mesh, SignalSpec const& spec) {
  Result<int> channels = checkSignalSource(spec, mesh, "target mesh");
  if (!channels) return channels.status();
  auto values = detail::VertexValues::build(mesh, spec, *channels);
  return std::unique_ptr<Signal>(std::make_unique<VertexAttributeSignal>(
      mesh.F, std::move(values), defaultEncoding(spec, *channels)));
}

}  // namespace sigparam
