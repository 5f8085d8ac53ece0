// Normal shooting, docs/FORMAT.md §5. The acceleration structure is triangle_bvh.h.
#include "sigparam/signal/normal_shooting.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "sigparam/mesh/normals.h"
#include "sigparam/util/parallel.h"
#include "triangle_bvh.h"
#include "vertex_values.h"

namespace sigparam {
namespace {

// A vertex attribute of the high mesh as values at its points.
class VertexSurfaceValues final : public SurfaceValues {
 public:
  VertexSurfaceValues(Mesh const& high, detail::VertexValues values) : F_(high.F), values_(std::move(values)) {}
  int channels() const override { return values_.channels; }
  void at(int face, Eigen::Vector3d const& b, double* out) const override {
    values_.interpolate(F_(face, 0), F_(face, 1), F_(face, 2), b[0], b[1], b[2], out);
  }

 private:
  MatrixX3i F_;
  detail::VertexValues values_;
};

class ShotSignal final : public Signal {
 public:
  ShotSignal(Mesh const& target, Mesh const& high, std::shared_ptr<SurfaceValues const> values, SignalEncoding enc,
             double max_distance, int threads)
      : V_(target.V),
        F_(target.F),
        N_(areaWeightedVertexNormals(target)),
        values_(std::move(values)),
        encoding_(std::move(enc)),
        max_distance_(max_distance),
        threads_(threads) {
    bvh_.build(high.V, high.F, threads);
  }

  bool valid() const { return bvh_.numTriangles() > 0; }
  int channels() const override { return values_->channels(); }
  SignalEncoding encoding() const override { return encoding_; }

  void evaluate(SurfacePoint const& sp, double* out) const override {
    detail::TriangleHit hit;
    if (!find(sp, &hit, nullptr)) {  // only for a non-finite p (caller bug): write zeros rather than garbage
      std::fill(out, out + values_->channels(), 0.0);
      return;
    }
    values_->at(hit.face, {hit.b0, hit.b1, hit.b2}, out);
  }

  // The point of the high mesh that docs/FORMAT.md §5 takes for sp; *shot (when given) says whether
  // it is the line's hit within D (else the closest-point fallback). hit->t becomes the distance
  // from p to that point. False only for a non-finite p.
  bool find(SurfacePoint const& sp, detail::TriangleHit* hit, bool* shot) const {
    assert(sp.face >= 0 && sp.face < F_.rows());
    int const a = F_(sp.face, 0), b = F_(sp.face, 1), c = F_(sp.face, 2);
    double const w0 = sp.bary[0], w1 = sp.bary[1], w2 = sp.bary[2];
    Eigen::Vector3d const p = w0 * V_.row(a).transpose() + w1 * V_.row(b).transpose() +
                              w2 * V_.row(c).transpose();
    Eigen::Vector3d const n = w0 * N_.row(a).transpose() + w1 * N_.row(b).transpose() +
                              w2 * N_.row(c).transpose();
    bool found = false;
    double const len = n.norm();
    if (len > 0 && std::isfinite(len)) found = bvh_.nearestLineHit(p, n / len, max_distance_, hit);
    if (shot) *shot = found;
    if (found) {
      hit->t = std::abs(hit->t);
      return true;
    }
    if (!bvh_.closestPoint(p, hit)) return false;
    hit->t = std::sqrt(hit->t);
    return true;
  }
  double maxDistance() const { return max_distance_; }

  // The indices of `points` in order of the target's faces (orderByFace).
  std::vector<int> faceOrder(std::vector<SurfacePoint> const& points) const {
    return orderByFace(points, 0, points.size(), static_cast<int>(F_.rows()));
  }

  // Evaluates the points in order of face (a counting sort, stable), so consecutive queries touch
  // the same parts of the hierarchy: in random face order the queries are cache-miss bound (about
  // 5x slower on fandisk). Each point's value does not depend on the order or the thread count.
  void evaluateMany(std::vector<SurfacePoint> const& points, Eigen::MatrixXd& out) const override {
    int const n = values_->channels();
    Eigen::Index const count = static_cast<Eigen::Index>(points.size());
    std::vector<int> const order = faceOrder(points);
    // Row-major scratch so each evaluate writes contiguous channels.
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> buf(count, n);
    // Fixed chunks of points (deterministic: each chunk writes its own rows of buf).
    constexpr Eigen::Index kChunk = 2048;
    int64_t const chunks = (count + kChunk - 1) / kChunk;
    (void)parallelFor(chunks, threads_, [&](int64_t c) {
      Eigen::Index const end = std::min(count, (c + 1) * kChunk);
      for (Eigen::Index k = c * kChunk; k < end; ++k) {
        int const i = order[static_cast<size_t>(k)];
        evaluate(points[static_cast<size_t>(i)], buf.row(i).data());
      }
    });
    out = buf;
  }

 private:
  MatrixX3d V_;
  MatrixX3i F_;
  MatrixX3d N_;
  std::shared_ptr<SurfaceValues const> values_;
  SignalEncoding encoding_;
  double max_distance_;
  int threads_;
  detail::TriangleBvh bvh_;
};

}  // namespace

Result<ShotStatistics> shotStatistics(Signal const& shot, std::vector<SurfacePoint> const& points, int threads) {
  auto const* s = dynamic_cast<ShotSignal const*>(&shot);
  if (!s) return invalidArgument("shotStatistics: not a signal made by makeShotSignal");
  ShotStatistics out;
  out.bound = s->maxDistance();
  out.points = static_cast<int64_t>(points.size());
  std::vector<double> distance(points.size(), 0.0);
  std::vector<char> missed(points.size(), 0);
  // The shots in order of face (points spread at random over the surface would each start the
  // hierarchy's descent cold); the statistics do not depend on the order.
  std::vector<int> const order = s->faceOrder(points);
  constexpr int64_t kChunk = 4096;
  int64_t const n = out.points, chunks = (n + kChunk - 1) / kChunk;
  (void)parallelFor(chunks, threads, [&](int64_t c) {
    for (int64_t k = c * kChunk; k < std::min(n, (c + 1) * kChunk); ++k) {
      size_t const i = static_cast<size_t>(order[static_cast<size_t>(k)]);
      detail::TriangleHit hit;
      bool shot_hit = false;
      if (s->find(points[i], &hit, &shot_hit)) distance[i] = hit.t;
      missed[i] = !shot_hit;
    }
  });
  for (char m : missed) out.missed += m;
  std::sort(distance.begin(), distance.end());
  for (double q : kShotQuantiles)
    out.distance_quantiles.push_back(distance.empty() ? 0.0 : distance[std::min(distance.size() - 1, size_t(q * distance.size()))]);
  return out;
}

Result<std::unique_ptr<Signal>> makeShotSignal(Mesh const& target, Mesh const& high,
                                               std::shared_ptr<SurfaceValues const> values,
                                               SignalEncoding const& encoding, ShootingOptions const& options) {
  if (!(options.max_distance_fraction >= 0) || !std::isfinite(options.max_distance_fraction)) {
    return invalidArgument("ShootingOptions.max_distance_fraction must be finite and >= 0");
  }
  if (!std::isfinite(options.max_distance)) return invalidArgument("ShootingOptions.max_distance must be finite");
  if (options.threads < 0) return invalidArgument("ShootingOptions.threads must be >= 0");
  if (target.numFaces() == 0) return invalidArgument("the target mesh has no triangles");
  if (!values) return invalidArgument("makeShotSignal: no values");
  double const D = options.max_distance >= 0 ? options.max_distance
                                             : options.max_distance_fraction * boundingBoxDiagonal(high);
  auto signal = std::make_unique<ShotSignal>(target, high, std::move(values), encoding, D, options.threads);
  if (!signal->valid()) {
    return invalidArgument("the high-resolution mesh has no non-degenerate triangle to shoot at");
  }
  return std::unique_ptr<Signal>(std::move(signal));
}

Result<std::unique_ptr<Signal>> makeShotSignal(Mesh const& target, Mesh const& high, SignalSpec const& spec,
                                               ShootingOptions const& options) {
  Result<int> channels = checkSignalSource(spec, high, "high-resolution mesh");
  if (!channels) return channels.status();
  auto values = std::make_shared<VertexSurfaceValues>(high, detail::VertexValues::build(high, spec, *channels));
  return makeShotSignal(target, high, std::move(values), defaultEncoding(spec, *channels), options);
}

}  // namespace sigparam
