#include "sigparam/signal/signal.h"

#include <cassert>

namespace sigparam {

std::vector<int> orderByFace(std::vector<SurfacePoint> const& points, size_t first, size_t end, int num_faces) {
  std::vector<int> order(end - first);
  std::vector<int> start(static_cast<size_t>(num_faces) + 1, 0);
  for (size_t i = first; i < end; ++i) {
    assert(points[i].face >= 0 && points[i].face < num_faces);
    ++start[static_cast<size_t>(points[i].face) + 1];
  }
  for (size_t f = 1; f < start.size(); ++f) start[f] += start[f - 1];
  for (size_t i = first; i < end; ++i) order[static_cast<size_t>(start[static_cast<size_t>(points[i].face)]++)] = static_cast<int>(i - first);
  return order;
}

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
