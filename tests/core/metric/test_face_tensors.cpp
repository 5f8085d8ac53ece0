#include "sigparam/metric/face_tensors.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "core/metric/metric_test_util.h"
#include "sigparam/mesh/topology.h"
#include "sigparam/metric/affine_rule.h"
#include "sigparam/metric/canonical_frame.h"

namespace sigparam {
namespace {

using testing_metric::PositionSignal;

// Relative Frobenius distance.
double relErr(Eigen::MatrixXd const& a, Eigen::MatrixXd const& b) {
  double const scale = std::max(a.norm(), b.norm());
  return scale > 0 ? (a - b).norm() / scale : 0.0;
}

// Per-channel quadratics g_c(p) = p^T S_c p + w_c . p + k_c of the 3-D position.
struct Quadratics {
  std::vector<Eigen::Matrix3d> S;
  std::vector<Eigen::Vector3d> w;
  explicit Quadratics(int channels, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int c = 0; c < channels; ++c) {
      Eigen::Matrix3d A;
      for (int i = 0; i < 9; ++i) A(i) = u(rng);
      S.push_back(0.5 * (A + A.transpose()));
      w.emplace_back(u(rng), u(rng), u(rng));
    }
  }
  void operator()(Eigen::Vector3d const& p, double* out) const {
    for (size_t c = 0; c < S.size(); ++c) out[c] = p.dot(S[c] * p) + w[c].dot(p) + 0.25 * c;
  }
};

class QuadraticHessiansAtFitLevel : public ::testing::TestWithParam<int> {};

// At every fit level: 0 (the subdivision's own, 3), 2, and 1 (the bake's for shot signals).
TEST_P(QuadraticHessiansAtFitLevel, AreExactOnIrregularTiltedPatch) {
  Mesh const m = testing_metric::tiltedJitteredPatch(9, 0.3, 7);
  Quadratics const q(3, 11);
  PositionSignal const sig(m, 3, [&](Eigen::Vector3d const& p, double* o) { q(p, o); });
  TensorOptions opt;
  opt.fit_levels = GetParam();
  Result<FaceTensors> r = computeFaceTensors(m, sig, opt);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  FaceTensors const& t = r.value();
  ASSERT_EQ(t.numFaces(), m.numFaces());
  double worst = 0;
  for (int f = 0; f < m.numFaces(); ++f) {
    Eigen::Vector3d const p0 = m.V.row(m.F(f, 0)).transpose(), p1 = m.V.row(m.F(f, 1)).transpose(),
                          p2 = m.V.row(m.F(f, 2)).transpose();
    CanonicalFrame const fr = canonicalTriangle(p0, p1, p2);
    ASSERT_TRUE(fr.valid);
    Eigen::Matrix<double, 3, 2> E;
    E << fr.axis[0], fr.axis[1];
    double const area = 0.5 * (p1 - p0).cross(p2 - p0).norm();
    Eigen::Matrix3d expected = Eigen::Matrix3d::Zero();
    for (size_t c = 0; c < q.S.size(); ++c) {
      Eigen::Matrix2d const H = E.transpose() * (2.0 * q.S[c]) * E;  // canonical-frame Hessian
      Eigen::Vector3d const h(H(0, 0), H(0, 1), H(1, 1));
      expected += area * h * h.transpose();
    }
    EXPECT_NEAR(t.area[f], area, 1e-15);
    EXPECT_TRUE(t.X[f].isApprox(fr.edge_matrix, 1e-15));
    worst = std::max(worst, relErr(t.htilde[f], expected));
  }
  EXPECT_LT(worst, 1e-6);
  RecordProperty("worst_relative_error", std::to_string(worst));
}
INSTANTIATE_TEST_SUITE_P(FaceTensors, QuadraticHessiansAtFitLevel, ::testing::Values(0, 2, 1));

CanonicalFrame faceFrame(Mesh const& m, int f) {
  return canonicalTriangle(m.V.row(m.F(f, 0)).transpose(), m.V.row(m.F(f, 1)).transpose(),
                           m.V.row(m.F(f, 2)).transpose());
}

TEST(FaceTensors, LinearSignalImtIsExactAndHessianVanishes) {
  Mesh const m = testing_metric::tiltedJitteredPatch(7, 0.3, 3);
  Eigen::Vector3d const w0(0.7, -1.3, 0.4), w1(-0.2, 0.5, 2.0);
  PositionSignal const sig(m, 2, [&](Eigen::Vector3d const& p, double* o) {
    o[0] = w0.dot(p) + 1.0;
    o[1] = w1.dot(p) - 3.0;
  });
  Result<FaceTensors> r = computeFaceTensors(m, sig);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  for (int f = 0; f < m.numFaces(); ++f) {
    CanonicalFrame const fr = faceFrame(m, f);
    // Gradient in canonical coordinates: [w . axis0, w . axis1].
    Eigen::Vector2d const g0(w0.dot(fr.axis[0]), w0.dot(fr.axis[1]));
    Eigen::Vector2d const g1(w1.dot(fr.axis[0]), w1.dot(fr.axis[1]));
    Eigen::Matrix2d const expected = r->area[f] * (g0 * g0.transpose() + g1 * g1.transpose());
    EXPECT_LT(relErr(r->imt[f], expected), 1e-10) << "face " << f;
    EXPECT_LT(r->htilde[f].norm(), 1e-8 * r->area[f]) << "face " << f;
    // The one-sided gradients at the three edges are the gradient itself (rows are channels).
    ASSERT_TRUE(r->hasEdgeGradients());
    for (int k = 0; k < 3; ++k) {
      Eigen::MatrixX2d const g = r->edgeGradient(f, k);
      ASSERT_EQ(g.rows(), 2);
      EXPECT_LT((g.row(0).transpose() - g0).norm(), 1e-9 * g0.norm()) << "face " << f << " edge " << k;
      EXPECT_LT((g.row(1).transpose() - g1).norm(), 1e-9 * g1.norm()) << "face " << f << " edge " << k;
    }
  }
}

// With a quadratic signal the three edge gradients of a face differ, and each is the mean gradient
// of the linear interpolants on the 8 subfaces (level 3) with a side on that edge: built here from
// the barycentric grid of the face, independently of the stencil code. A mix-up of the edge index
// convention (edge opposite corner k) would put another edge's gradient there.
TEST(FaceTensors, EdgeGradientIsTheMeanOfTheSubfacesAlongThatEdge) {
  Mesh const m = testing_metric::tiltedJitteredPatch(5, 0.3, 7);
  Eigen::Matrix3d A;
  A << 1.0, 0.3, -0.2, 0.3, -0.5, 0.4, -0.2, 0.4, 0.8;
  Eigen::Vector3d const b(0.2, -0.1, 0.5);
  auto q = [&](Eigen::Vector3d const& p) { return p.dot(A * p) + b.dot(p); };
  PositionSignal const sig(m, 1, [&](Eigen::Vector3d const& p, double* o) { o[0] = q(p); });
  Result<FaceTensors> r = computeFaceTensors(m, sig);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  int const N = 8;
  for (int f = 0; f < m.numFaces(); ++f) {
    CanonicalFrame const fr = faceFrame(m, f);
    Eigen::Vector3d const p0 = m.V.row(m.F(f, 0)).transpose();
    auto canon = [&](Eigen::Vector3d const& p) {
      return Eigen::Vector2d((p - p0).dot(fr.axis[0]), (p - p0).dot(fr.axis[1]));
    };
    double spread = 0;
    std::array<Eigen::Vector2d, 3> expected;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d const xa = m.V.row(m.F(f, (k + 1) % 3)).transpose();
      Eigen::Vector3d const xb = m.V.row(m.F(f, (k + 2) % 3)).transpose();
      Eigen::Vector3d const xk = m.V.row(m.F(f, k)).transpose();
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (int i = 0; i < N; ++i) {
        Eigen::Vector3d const c0 = xa + (xb - xa) * (double(i) / N);
        Eigen::Vector3d const c1 = xa + (xb - xa) * (double(i + 1) / N);
        Eigen::Vector3d const c2 = c0 + (xk - xa) / N;
        Eigen::Matrix2d E;
        E.col(0) = canon(c1) - canon(c0);
        E.col(1) = canon(c2) - canon(c0);
        Eigen::RowVector2d const d(q(c1) - q(c0), q(c2) - q(c0));
        mean += (d * E.inverse()).transpose();
      }
      expected[k] = mean / N;
    }
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT((r->edgeGradient(f, k).row(0).transpose() - expected[k]).norm(), 1e-9)
          << "face " << f << " edge " << k;
      spread = std::max(spread, (expected[k] - expected[(k + 1) % 3]).norm());
    }
    EXPECT_GT(spread, 1e-3) << "face " << f;  // the edges are told apart
  }
}

// The edge gradients are one-sided: with a kink along a line of mesh edges, the faces on either side
// see their own side's slope at that edge (not a blend across it).
TEST(FaceTensors, EdgeGradientsAreOneSidedAtAKink) {
  Mesh const m = testing_metric::unitSquare(8);  // x = 0.5 is a line of vertical edges
  PositionSignal const sig(m, 1, [](Eigen::Vector3d const& p, double* o) {
    o[0] = std::abs(p.x() - 0.5) + 0.25 * p.y();
  });
  Result<FaceTensors> r = computeFaceTensors(m, sig);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  for (int f = 0; f < m.numFaces(); ++f) {
    CanonicalFrame const fr = faceFrame(m, f);
    double const cx = (m.V(m.F(f, 0), 0) + m.V(m.F(f, 1), 0) + m.V(m.F(f, 2), 0)) / 3;
    Eigen::Vector3d const w(cx < 0.5 ? -1.0 : 1.0, 0.25, 0.0);
    Eigen::Vector2d const g(w.dot(fr.axis[0]), w.dot(fr.axis[1]));
    for (int k = 0; k < 3; ++k)
      EXPECT_LT((r->edgeGradient(f, k).row(0).transpose() - g).norm(), 1e-9)
          << "face " << f << " edge " << k;
  }
}

// A smooth non-polynomial signal on a curved surface: the fit is not exact, so the affine rule is
// checked on genuinely estimated Hessians.
Mesh wavySurface() {
  Mesh m = testing_metric::tiltedJitteredPatch(8, 0.25, 5);
  for (int v = 0; v < m.numVertices(); ++v) m.V(v, 2) += 0.15 * std::sin(4 * m.V(v, 0) + m.V(v, 1));
  return m;
}
void wavySignal(Eigen::Vector3d const& p, double* o) {
  o[0] = std::sin(3 * p.x()) * std::cos(2 * p.y()) + p.z();
  o[1] = std::exp(0.5 * p.x() - p.y()) + p.z() * p.z();
  o[2] = std::cos(p.x() + 2 * p.y() - p.z());
}

class AffineRuleAtFitLevel : public ::testing::TestWithParam<int> {};

TEST_P(AffineRuleAtFitLevel, EqualsRefitInTransformedFrame) {
  Mesh const m = wavySurface();
  PositionSignal const sig(m, 3, wavySignal);
  TensorOptions opt;
  opt.fit_levels = GetParam();
  Result<FaceTensors> r = computeFaceTensors(m, sig, opt);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  Result<TensorSampling> sampling = TensorSampling::build(m, opt);
  ASSERT_TRUE(sampling.isOk());
  Eigen::MatrixXd samples;
  sig.evaluateMany(sampling->points(), samples);

  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1, 1);
  TensorSampling::Stencil st;
  double worst_h = 0, worst_imt = 0, worst_self = 0;
  int const nsub = sampling->numSubfaces(), nfit = sampling->numFitSubfaces();
  int const levels = opt.fit_levels == 0 ? opt.subdivision_levels : opt.fit_levels;
  ASSERT_EQ(nfit, 1 << (2 * levels));
  ASSERT_EQ(nsub, 64);
  for (int f = 0; f < m.numFaces(); f += 3) {
    sampling->stencil(f, st);
    ASSERT_TRUE(st.valid);
    // Random affine texture map of this face: u = A x + b. Then U = A X and J = X U^-1 = A^-1.
    Eigen::Matrix2d A;
    do {
      A << u(rng) * 2, u(rng) * 2, u(rng) * 2, u(rng) * 2;
    } while (std::abs(A.determinant()) < 0.3);
    Eigen::Vector2d const b(u(rng), u(rng));
    Eigen::Matrix2d const U = A * st.X;
    Eigen::Matrix2d const J = textureToCanonical(st.X, U);
    EXPECT_TRUE(J.isApprox(A.inverse(), 1e-12));

    // Refit the same samples in the canonical frame (must equal computeFaceTensors) and at A x + b.
    Eigen::Matrix3d h_canon = Eigen::Matrix3d::Zero(), h_tex = Eigen::Matrix3d::Zero();
    Eigen::Matrix2d imt_canon = Eigen::Matrix2d::Zero(), imt_tex = Eigen::Matrix2d::Zero();
    double const sub_area = st.area / nsub;
    ASSERT_EQ(static_cast<int>(st.fit_offset.size()), nfit + 1);
    for (int sf = 0; sf < nfit; ++sf) {
      int const k = st.fit_offset[sf + 1] - st.fit_offset[sf];
      Eigen::MatrixXd P(k, 2), PT(k, 2), Y(k, 3);
      for (int i = 0; i < k; ++i) {
        int const c = st.fit[st.fit_offset[sf] + i];
        P.row(i) = st.position[c].transpose();
        PT.row(i) = (A * st.position[c] + b).transpose();
        Y.row(i) = samples.row(st.sample[c]);
      }
      h_canon += hessianOuterSum(fitQuadraticHessians(P, Y));
      h_tex += hessianOuterSum(fitQuadraticHessians(PT, Y));
    }
    for (int sf = 0; sf < nsub; ++sf) {
      Eigen::Matrix<double, 3, 2> C, CT;
      Eigen::MatrixXd YC(3, 3);
      for (int i = 0; i < 3; ++i) {
        int const c = st.corners[sf][i];
        C.row(i) = st.position[c].transpose();
        CT.row(i) = (A * st.position[c] + b).transpose();
        YC.row(i) = samples.row(st.sample[c]);
      }
      imt_canon += linearGradientImt(C, YC, sub_area);
      imt_tex += linearGradientImt(CT, YC, sub_area);
    }
    h_canon *= st.area / nfit;
    h_tex *= st.area / nfit;
    worst_self = std::max(worst_self, relErr(h_canon, r->htilde[f]));
    worst_self = std::max(worst_self, relErr(imt_canon, r->imt[f]));
    worst_h = std::max(worst_h, relErr(transformHtilde(r->htilde[f], J), h_tex));
    worst_imt = std::max(worst_imt, relErr(transformImt(r->imt[f], J), imt_tex));
  }
  EXPECT_LT(worst_self, 1e-12);
  EXPECT_LT(worst_h, 1e-9);
  EXPECT_LT(worst_imt, 1e-9);
  // The wrong direction of J (U X^-1 instead of X U^-1) must not pass.
  sampling->stencil(0, st);
  Eigen::Matrix2d A;
  A << 1.5, 0.3, -0.4, 0.8;
  Eigen::Matrix2d const Jwrong = A;
  Eigen::Matrix3d const ok = transformHtilde(r->htilde[0], A.inverse());
  EXPECT_GT(relErr(transformHtilde(r->htilde[0], Jwrong), ok), 1e-2);
}
INSTANTIATE_TEST_SUITE_P(FaceTensors, AffineRuleAtFitLevel, ::testing::Values(0, 1));

// A coarser fit level fits at the centroids of the coarser subdivision's subfaces, from the same
// fine subvertices, nearest first; the samples, the subfaces and the IMT stay the fine level's.
TEST(FaceTensors, CoarserFitLevelFitsAtTheCoarseSubfacesFromTheSameSamples) {
  Mesh const m = wavySurface();
  PositionSignal const sig(m, 3, wavySignal);
  TensorOptions fine, coarse;
  fine.fit_points = coarse.fit_points = 40;  // the bake's
  coarse.fit_levels = 2;
  Result<TensorSampling> sf = TensorSampling::build(m, fine), sc = TensorSampling::build(m, coarse);
  ASSERT_TRUE(sf.isOk() && sc.isOk());
  EXPECT_EQ(sc->numSubfaces(), 64);
  EXPECT_EQ(sc->numFitSubfaces(), 16);
  EXPECT_EQ(sf->numFitSubfaces(), 64);
  EXPECT_EQ(sc->points().size(), sf->points().size());
  TensorSampling::Stencil a, b;
  for (int f = 0; f < m.numFaces(); f += 5) {
    sf->stencil(f, a);
    sc->stencil(f, b);
    ASSERT_EQ(a.position, b.position);
    ASSERT_EQ(a.sample, b.sample);
    // In the fine lattice's coordinates (steps: subvertex 1 and subvertex N + 1 = 9 from 0), each
    // coarse subface is a triangle of side 2 whose centroid is the mean of the four fine
    // subfaces' centroids inside it (the 1-to-4 rule).
    Eigen::Matrix2d E;
    E << a.position[1] - a.position[0], a.position[9] - a.position[0];
    Eigen::Matrix2d const Einv = E.inverse();
    auto lattice = [&](Eigen::Vector2d const& p) -> Eigen::Vector2d { return Einv * (p - a.position[0]); };
    std::vector<Eigen::Vector2d> mean(16, Eigen::Vector2d::Zero());
    std::vector<int> count(16, 0);
    for (int q = 0; q < 64; ++q) {
      Eigen::Vector2d cq = Eigen::Vector2d::Zero();
      for (int i : a.corners[q]) cq += a.position[i] / 3.0;
      Eigen::Vector2d const l = lattice(cq) / 2.0;  // coarse units
      int const A = static_cast<int>(std::floor(l.x())), B = static_cast<int>(std::floor(l.y()));
      bool const up = (l.x() - A) + (l.y() - B) < 1;
      // The coarse subfaces in the order of the fine ones: rows B, in each A, up then down.
      int s = 0;
      for (int bb = 0; bb < B; ++bb) s += 2 * (4 - bb) - 1;
      s += 2 * A + (up ? 0 : 1);
      ASSERT_LT(s, 16);
      mean[s] += cq / 4.0;
      ++count[s];
    }
    for (int s = 0; s < 16; ++s) {
      Eigen::Vector2d const c = b.fit_centre[s];
      EXPECT_EQ(count[s], 4) << "face " << f << " fit subface " << s;
      EXPECT_LT((mean[s] - c).norm(), 1e-12 * (1 + c.norm())) << "face " << f << " fit subface " << s;
      // Nearest first, and truly the nearest of all candidates.
      std::vector<double> d;
      for (auto const& p : b.position) d.push_back((p - c).squaredNorm());
      std::vector<double> sorted = d;
      std::sort(sorted.begin(), sorted.end());
      for (int i = 0; i < b.fit_offset[s + 1] - b.fit_offset[s]; ++i)
        EXPECT_NEAR(d[b.fit[b.fit_offset[s] + i]], sorted[i], 1e-12);
    }
  }
  // The IMT and the edge gradients are the fine subfaces' (the fit level does not enter them).
  Result<FaceTensors> tf = computeFaceTensors(m, sig, fine), tc = computeFaceTensors(m, sig, coarse);
  ASSERT_TRUE(tf.isOk() && tc.isOk());
  for (int f = 0; f < m.numFaces(); ++f) {
    EXPECT_EQ(tf->imt[f], tc->imt[f]);
    EXPECT_EQ(tf->X[f], tc->X[f]);
  }
  EXPECT_EQ(tf->edge_gradient, tc->edge_gradient);
  // H~ differs (other fits) but estimates the same mean of H over the face: per face within
  // RecordProperty's figure, and over the whole surface closer still.
  double worst = 0;
  Eigen::Matrix3d sum_f = Eigen::Matrix3d::Zero(), sum_c = Eigen::Matrix3d::Zero();
  for (int f = 0; f < m.numFaces(); ++f) {
    worst = std::max(worst, relErr(tc->htilde[f], tf->htilde[f]));
    sum_f += tf->htilde[f];
    sum_c += tc->htilde[f];
  }
  double const total = relErr(sum_c, sum_f);
  EXPECT_GT(worst, 0);
  EXPECT_LT(worst, 0.15);
  EXPECT_LT(total, 0.02);
  RecordProperty("worst_relative_difference", std::to_string(worst));
  RecordProperty("total_relative_difference", std::to_string(total));
  // The bake's level, 1: four fits per face, a coarser quadrature of the same mean. This surface's
  // faces are large against its signal's detail (H varies across each), so its total moves by
  // 8 %; on the bundled models the bake's SAE stayed within 3 % (docs/BENCHMARKS.md).
  TensorOptions bake = coarse;
  bake.fit_levels = 1;
  Result<FaceTensors> t1 = computeFaceTensors(m, sig, bake);
  ASSERT_TRUE(t1.isOk());
  Eigen::Matrix3d sum_1 = Eigen::Matrix3d::Zero();
  for (int f = 0; f < m.numFaces(); ++f) sum_1 += t1->htilde[f];
  double const total1 = relErr(sum_1, sum_f);
  EXPECT_LT(total1, 0.12);
  RecordProperty("total_relative_difference_level_1", std::to_string(total1));
}

TEST(FaceTensors, SharedSubverticesAreSampledOnce) {
  Mesh const m = wavySurface();
  TensorOptions opt;
  Result<TensorSampling> s = TensorSampling::build(m, opt);
  ASSERT_TRUE(s.isOk());
  std::vector<int> const weld = weldByPosition(m);
  FaceAdjacency const adj = faceAdjacency(m, weld);
  int const nf = m.numFaces(), ne = (3 * nf + adj.boundary_edges) / 2;
  int nv = 0;
  for (int v = 0; v < m.numVertices(); ++v) nv += weld[v] == v;
  int const N = 8;
  EXPECT_EQ(static_cast<int>(s->points().size()), nv + (N - 1) * ne + nf * (N - 1) * (N - 2) / 2);
  EXPECT_EQ(s->numSubfaces(), 64);
  EXPECT_EQ(s->numSubvertices(), 45);
  // Each sample point is the same 3-D point wherever a face refers to it.
  TensorSampling::Stencil st;
  for (int f = 0; f < nf; ++f) {
    s->stencil(f, st);
    for (int i = 0; i < s->numSubvertices(); ++i) {
      SurfacePoint const& sp = s->points()[st.sample[i]];
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (int c = 0; c < 3; ++c) p += sp.bary[c] * m.V.row(m.F(sp.face, c)).transpose();
      CanonicalFrame const fr = canonicalTriangle(m.V.row(m.F(f, 0)).transpose(),
                                                  m.V.row(m.F(f, 1)).transpose(),
                                                  m.V.row(m.F(f, 2)).transpose());
      Eigen::Vector3d const q = m.V.row(m.F(f, 0)).transpose() + fr.axis[0] * st.position[i].x() +
                                fr.axis[1] * st.position[i].y();
      ASSERT_LT((p - q).norm(), 1e-12) << "face " << f << " subvertex " << i;
    }
    // A full stencil: 45 own + 36 per neighbour.
    int nn = 0;
    for (int i = 0; i < 3; ++i) nn += adj.neighbour[f][i] >= 0;
    EXPECT_EQ(static_cast<int>(st.position.size()), 45 + 36 * nn);
    for (int sf = 0; sf < s->numFitSubfaces(); ++sf)
      EXPECT_GE(st.fit_offset[sf + 1] - st.fit_offset[sf], 15);
  }
}

TEST(FaceTensors, NearestSubverticesIncludeNeighboursNearEdges) {
  Mesh const m = wavySurface();
  Result<TensorSampling> s = TensorSampling::build(m);
  ASSERT_TRUE(s.isOk());
  TensorSampling::Stencil st;
  std::vector<int> const weld = weldByPosition(m);
  FaceAdjacency const adj = faceAdjacency(m, weld);
  int interior_face = -1;
  for (int f = 0; f < m.numFaces() && interior_face < 0; ++f)
    if (adj.neighbour[f][0] >= 0 && adj.neighbour[f][1] >= 0 && adj.neighbour[f][2] >= 0)
      interior_face = f;
  ASSERT_GE(interior_face, 0);
  s->stencil(interior_face, st);
  int from_neighbours = 0;
  ASSERT_EQ(s->numFitSubfaces(), s->numSubfaces());  // the default: fits at the subfaces
  for (int sf = 0; sf < s->numFitSubfaces(); ++sf) {
    // Sorted by distance to the centroid, and truly the nearest (brute force check).
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (int i : st.corners[sf]) c += st.position[i] / 3.0;
    EXPECT_LT((c - st.fit_centre[sf]).norm(), 1e-12);
    std::vector<double> d;
    for (auto const& p : st.position) d.push_back((p - c).squaredNorm());
    std::vector<double> sorted = d;
    std::sort(sorted.begin(), sorted.end());
    for (int i = 0; i < st.fit_offset[sf + 1] - st.fit_offset[sf]; ++i) {
      int const cand = st.fit[st.fit_offset[sf] + i];
      EXPECT_NEAR(d[cand], sorted[i], 1e-12);
      from_neighbours += cand >= s->numSubvertices();
    }
  }
  EXPECT_GT(from_neighbours, 0);
}

TEST(FaceTensors, ResultIsIdenticalForAnyThreadCount) {
  Mesh const m = wavySurface();
  PositionSignal const sig(m, 3, wavySignal);
  TensorOptions o1;
  o1.threads = 1;
  TensorOptions o3 = o1;
  o3.threads = 3;
  o3.batch_size = 97;  // many batches
  Result<FaceTensors> a = computeFaceTensors(m, sig, o1);
  Result<FaceTensors> b = computeFaceTensors(m, sig, o3);
  ASSERT_TRUE(a.isOk() && b.isOk());
  for (int f = 0; f < m.numFaces(); ++f) {
    EXPECT_EQ(std::memcmp(a->htilde[f].data(), b->htilde[f].data(), sizeof(double) * 9), 0);
    EXPECT_EQ(std::memcmp(a->imt[f].data(), b->imt[f].data(), sizeof(double) * 4), 0);
  }
}

TEST(FaceTensors, RejectsBadOptionsAndMeshesAndHonoursCancel) {
  Mesh m = testing_metric::unitSquare(3);
  PositionSignal const sig(m, 1, [](Eigen::Vector3d const& p, double* o) { o[0] = p.x(); });
  TensorOptions bad;
  bad.fit_points = 5;
  EXPECT_EQ(computeFaceTensors(m, sig, bad).status().code(), StatusCode::kInvalidArgument);
  bad = {};
  bad.subdivision_levels = 0;
  EXPECT_EQ(computeFaceTensors(m, sig, bad).status().code(), StatusCode::kInvalidArgument);
  bad = {};
  bad.fit_levels = 4;  // finer than the subdivision (3)
  EXPECT_EQ(computeFaceTensors(m, sig, bad).status().code(), StatusCode::kInvalidArgument);
  bad.fit_levels = -1;
  EXPECT_EQ(computeFaceTensors(m, sig, bad).status().code(), StatusCode::kInvalidArgument);
  Result<FaceTensors> cancelled =
      computeFaceTensors(m, sig, {}, [](Progress const&) { return false; });
  EXPECT_EQ(cancelled.status().code(), StatusCode::kCancelled);
  PositionSignal const nan_sig(m, 1, [](Eigen::Vector3d const&, double* o) { o[0] = NAN; });
  EXPECT_EQ(computeFaceTensors(m, nan_sig).status().code(), StatusCode::kInvalidArgument);
  Mesh broken = m;
  broken.F(0, 1) = 1000;
  EXPECT_EQ(computeFaceTensors(broken, sig).status().code(), StatusCode::kInvalidArgument);
  Mesh inf = m;
  inf.V(0, 0) = INFINITY;
  EXPECT_EQ(computeFaceTensors(inf, sig).status().code(), StatusCode::kInvalidArgument);
}

TEST(FaceTensors, DegenerateFaceGetsZeroTensorsAndOthersStayExact) {
  Mesh m = testing_metric::unitSquare(4);
  // Add a zero-area face on three collinear existing vertices (0, 1, 2 on the bottom row).
  m.F.conservativeResize(m.numFaces() + 1, 3);
  m.F.row(m.numFaces() - 1) << 0, 1, 2;
  PositionSignal const sig(m, 1, [](Eigen::Vector3d const& p, double* o) {
    o[0] = 2 * p.x() * p.x() + p.y() * p.y();
  });
  Result<FaceTensors> r = computeFaceTensors(m, sig);
  ASSERT_TRUE(r.isOk()) << r.status().toString();
  EXPECT_TRUE(r->htilde.back().isZero(0));
  EXPECT_TRUE(r->X.back().isZero(0));
  // The other faces keep their exact H~ (the degenerate neighbour's samples lie on the surface).
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  S(0, 0) = 2;
  S(1, 1) = 1;
  for (int f = 0; f + 1 < m.numFaces(); ++f) {
    CanonicalFrame const fr = canonicalTriangle(m.V.row(m.F(f, 0)).transpose(),
                                                m.V.row(m.F(f, 1)).transpose(),
                                                m.V.row(m.F(f, 2)).transpose());
    Eigen::Matrix<double, 3, 2> E;
    E << fr.axis[0], fr.axis[1];
    Eigen::Matrix2d const H = E.transpose() * (2.0 * S) * E;
    Eigen::Vector3d const h(H(0, 0), H(0, 1), H(1, 1));
    EXPECT_LT(relErr(r->htilde[f], r->area[f] * h * h.transpose()), 1e-8) << "face " << f;
  }
}

TEST(FaceTensors, FitOfExplicitSamplesRecoversQuadratic) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixXd P(15, 2), Y(15, 2);
  for (int i = 0; i < 15; ++i) {
    double const s = u(rng), t = u(rng) * 0.1;  // anisotropic cloud
    P.row(i) << 100 + s, -50 + t;
    double const ds = s, dt = t;
    Y(i, 0) = 3 * ds * ds - 2 * dt * dt + 0.5 * ds * dt + ds - 4;
    Y(i, 1) = -ds * ds + 7 * dt * dt + dt;
  }
  Eigen::Matrix<double, 3, Eigen::Dynamic> const h = fitQuadraticHessians(P, Y);
  EXPECT_NEAR(h(0, 0), 6, 1e-8);
  EXPECT_NEAR(h(1, 0), 0.5, 1e-8);
  EXPECT_NEAR(h(2, 0), -4, 1e-7);
  EXPECT_NEAR(h(0, 1), -2, 1e-8);
  EXPECT_NEAR(h(1, 1), 0, 1e-8);
  EXPECT_NEAR(h(2, 1), 14, 1e-7);
  // Collinear samples: rank deficient, still finite.
  Eigen::MatrixXd L(10, 2), YL(10, 1);
  for (int i = 0; i < 10; ++i) {
    L.row(i) << i, 2 * i;
    YL(i, 0) = i * i;
  }
  EXPECT_TRUE(fitQuadraticHessians(L, YL).allFinite());
}

}  // namespace
}  // namespace sigparam
