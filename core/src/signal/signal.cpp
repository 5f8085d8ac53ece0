#include "sigparam/signal/signal.h"

namespace sigparam {

void Signal::evaluateMany(std::vector<SurfacePoint> const& points, Eigen::MatrixXd& out) const {
  int const n = channels();
  out.resize(static_cast<Eigen::Index>(points.size()), n);
  std::vector<double> buf(n);
  for (size_t i = 0; i < points.size(); ++i) {
    evaluate(points[i], buf.data());
    for (int c = 0; c < n; ++c) out(static_cast<Eigen::Index>(i), c) = buf[c];
  }
}

}  // namespace sigparam
