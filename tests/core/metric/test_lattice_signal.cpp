// The tensors' kept samples (TensorOptions::keep_samples, FaceTensors::samples) and the signal that
// answers from them (metric/lattice_signal.h).
#include "sigparam/metric/lattice_signal.h"

#include <gtest/gtest.h>

#include <atomic>

#include "core/metric/metric_test_util.h"
#include "sigparam/metric/face_tensors.h"

namespace sigparam {
namespace {

using testing_metric::PositionSignal;

void smooth(Eigen::Vector3d const& p, double* out) {
  out[0] = std::sin(3 * p.x()) + p.y() * p.y();
  out[1] = std::cos(2 * p.y() + p.z()) - p.x() * p.y();
}

// The wrapped signal, counting the points it is asked for.
class Counting final : public Signal {
 public:
  explicit Counting(Signal const& s) : s_(s) {}
  int channels() const override { return s_.channels(); }
  SignalEncoding encoding() const override { return s_.encoding(); }
  void evaluate(SurfacePoint const& p, double* out) const override {
    ++asked;
    s_.evaluate(p, out);
  }
  void evaluateMany(std::vector<SurfacePoint> const& pts, Eigen::MatrixXd& out) const override {
    asked += static_cast<int64_t>(pts.size());
    s_.evaluateMany(pts, out);
  }
  mutable std::atomic<int64_t> asked{0};

 private:
  Signal const& s_;
};

TEST(LatticeSignal, KeptSamplesAreTheSignalAtEveryFacesSubvertices) {
  Mesh const m = testing_metric::tiltedJitteredPatch(5, 0.3, 7);
  PositionSignal const s(m, 2, smooth);
  TensorOptions o;
  o.keep_samples = true;
  auto t = computeFaceTensors(m, s, o);
  ASSERT_TRUE(t.isOk()) << t.status().toString();
  ASSERT_NE(t->samples, nullptr);
  LatticeSamples const& k = *t->samples;
  EXPECT_EQ(k.N, 8);
  EXPECT_EQ(k.channels, 2);
  EXPECT_EQ(k.numFaces(), m.numFaces());
  for (int f = 0; f < m.numFaces(); ++f)
    for (int b = 0; b <= k.N; ++b)
      for (int a = 0; a + b <= k.N; ++a) {
        SurfacePoint p;
        p.face = f;
        p.bary = Eigen::Vector3d(k.N - a - b, a, b) / k.N;
        double want[2];
        s.evaluate(p, want);
        double const* got = k.at(f, a, b);
        // A shared subvertex was sampled from another face: the same point up to rounding.
        EXPECT_NEAR(got[0], want[0], 1e-12);
        EXPECT_NEAR(got[1], want[1], 1e-12);
      }
  // Without the option nothing is kept.
  auto plain = computeFaceTensors(m, s, TensorOptions{});
  ASSERT_TRUE(plain.isOk());
  EXPECT_EQ(plain->samples, nullptr);
}

TEST(LatticeSignal, AnswersLatticePointsFromTheSamplesAndAsksForTheRest) {
  Mesh const m = testing_metric::tiltedJitteredPatch(4, 0.3, 3);
  PositionSignal const s(m, 2, smooth);
  TensorOptions o;
  o.keep_samples = true;
  o.subdivision_levels = 2;  // N = 4
  auto t = computeFaceTensors(m, s, o);
  ASSERT_TRUE(t.isOk());
  Counting const base(s);
  auto const cached = makeLatticeSignal(base, *t->samples);
  std::vector<SurfacePoint> pts;
  for (int f = 0; f < m.numFaces(); ++f) {
    SurfacePoint p;
    p.face = f;
    p.bary = Eigen::Vector3d(1, 2, 1) / 4;  // a lattice point (a = 2, b = 1)
    pts.push_back(p);
    p.bary = Eigen::Vector3d(1, 1, 2) / 4;  // another one
    pts.push_back(p);
    p.bary = Eigen::Vector3d(0.3, 0.3, 0.4);  // between subvertices
    pts.push_back(p);
    p.bary = Eigen::Vector3d(5, 1, 2) / 8;  // a subvertex of a finer lattice only
    pts.push_back(p);
  }
  Eigen::MatrixXd many;
  cached->evaluateMany(pts, many);
  ASSERT_EQ(many.rows(), static_cast<Eigen::Index>(pts.size()));
  EXPECT_EQ(base.asked.load(), 2 * m.numFaces()) << "only the points off the lattice";
  for (size_t i = 0; i < pts.size(); ++i) {
    double want[2], one[2];
    s.evaluate(pts[i], want);
    cached->evaluate(pts[i], one);
    for (int c = 0; c < 2; ++c) {
      EXPECT_NEAR(many(static_cast<Eigen::Index>(i), c), want[c], 1e-12) << i;
      EXPECT_EQ(many(static_cast<Eigen::Index>(i), c), one[c]) << i;
    }
  }
  EXPECT_EQ(base.asked.load(), 4 * m.numFaces()) << "evaluate() asks for the same points as evaluateMany()";
  // A lattice point is answered from the very sample the tensors took.
  double v[2];
  cached->evaluate(pts[0], v);
  EXPECT_EQ(v[0], t->samples->at(0, 2, 1)[0]);
}

}  // namespace
}  // namespace sigparam
