#include "sigparam/metric/lattice_signal.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace sigparam {
namespace {

class LatticeSignal final : public Signal {
 public:
  LatticeSignal(Signal const& base, LatticeSamples const& samples) : base_(base), samples_(samples) {
    assert(base.channels() == samples.channels);
  }
  int channels() const override { return base_.channels(); }
  SignalEncoding encoding() const override { return base_.encoding(); }

  void evaluate(SurfacePoint const& p, double* out) const override {
    if (double const* v = find(p)) {
      std::copy(v, v + samples_.channels, out);
    } else {
      base_.evaluate(p, out);
    }
  }

  // The lattice points from the samples; the others in one call of the wrapped signal's.
  void evaluateMany(std::vector<SurfacePoint> const& points, Eigen::MatrixXd& out) const override {
    int const n = samples_.channels;
    out.resize(static_cast<Eigen::Index>(points.size()), n);
    std::vector<SurfacePoint> rest;
    std::vector<Eigen::Index> rest_at;
    for (size_t i = 0; i < points.size(); ++i) {
      if (double const* v = find(points[i])) {
        for (int c = 0; c < n; ++c) out(static_cast<Eigen::Index>(i), c) = v[c];
      } else {
        rest.push_back(points[i]);
        rest_at.push_back(static_cast<Eigen::Index>(i));
      }
    }
    if (rest.empty()) return;
    Eigen::MatrixXd asked;
    base_.evaluateMany(rest, asked);
    if (asked.rows() != static_cast<Eigen::Index>(rest.size()) || asked.cols() != n) {
      out = asked;  // the wrapped signal's wrong shape, for the caller to see
      return;
    }
    for (size_t k = 0; k < rest.size(); ++k) out.row(rest_at[k]) = asked.row(static_cast<Eigen::Index>(k));
  }

 private:
  // The sample at p when p is a lattice subvertex of its face, else null.
  double const* find(SurfacePoint const& p) const {
    int const N = samples_.N;
    if (p.face < 0 || p.face >= samples_.numFaces()) return nullptr;
    double const x = p.bary[1] * N, y = p.bary[2] * N;
    double const a = std::round(x), b = std::round(y);
    if (!(std::abs(x - a) <= 1e-9 && std::abs(y - b) <= 1e-9 && a >= 0 && b >= 0 && a + b <= N)) return nullptr;
    if (!(std::abs(p.bary[0] * N - (N - a - b)) <= 1e-9)) return nullptr;
    return samples_.at(p.face, static_cast<int>(a), static_cast<int>(b));
  }

  Signal const& base_;
  LatticeSamples const& samples_;
};

}  // namespace

std::unique_ptr<Signal> makeLatticeSignal(Signal const& base, LatticeSamples const& samples) {
  return std::make_unique<LatticeSignal>(base, samples);
}

}  // namespace sigparam
