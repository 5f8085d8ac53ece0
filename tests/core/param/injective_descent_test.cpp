// The optimizer never leaves the space of embeddings, even for an energy with no barrier that pulls the
// chart into an inverted, self-overlapping configuration; the Hessian proxy is symmetric PSD.
#include "sigparam/param/injective_descent.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

#include "core/param/param_test_support.h"
#include "sigparam/param/chart_energy.h"
#include "sigparam/param/embedding.h"

namespace sigparam {
namespace {

// The 40×3 strip (10 × 0.5 in 3-D) bent in UV into an arc of `turns` turns, radii 1 to 1.5: its two
// ends, 10 apart on the surface, come within 2π(1 − turns) of each other in UV.
struct BentStrip {
  MatrixX3i F;
  MatrixX3d V;
  std::vector<int> loop;
  MatrixX2d arc(double turns) const {
    MatrixX2d uv(V.rows(), 2);
    for (int v = 0; v < V.rows(); ++v) {
      double const phi = -2 * M_PI * turns * V(v, 0) / 10.0, r = 1 + V(v, 1);
      uv.row(v) << r * std::cos(phi), r * std::sin(phi);
    }
    return uv;
  }
};
BentStrip bentStrip() {
  BentStrip s;
  int const nx = 40, ny = 3;
  s.V.resize((nx + 1) * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) s.V.row(j * (nx + 1) + i) << 10.0 * i / nx, 0.5 * j / ny, 0;
  s.F.resize(2 * nx * ny, 3);
  for (int j = 0, f = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      int const a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      s.F.row(f++) << a, b, d;
      s.F.row(f++) << a, d, c;
    }
  s.loop = checkDiskTopology(s.F, s.V.rows()).value();
  return s;
}

TEST(MinimizeInjective, StaysAnEmbeddingUnderAnEnergyThatWantsToFold) {
  // Part 1: pull the left half of a real chart onto its right half (needs flips to get there).
  {
    ChartProblem const p = param_test::loadChartProblem("nefertiti-low.glb");
    std::vector<int> const loop = checkDiskTopology(p.F, p.V.rows()).value();
    MatrixX2d uv = tutteEmbedding(p.F, p.V).value();
    MatrixX2d target = uv;
    for (int v = 0; v < uv.rows(); ++v)
      if (target(v, 0) < 0) target(v, 0) = -target(v, 0) + 0.3;
    ChartObjective E = [&](MatrixX2d const& x, MatrixX2d* g) {
      MatrixX2d const d = x - target;
      if (g) *g = 2 * d;
      return d.squaredNorm();
    };
    double const e0 = E(uv, nullptr);
    DescentOptions o;
    o.max_iterations = 300;
    auto r = minimizeInjective(p.F, p.V, loop, E, {}, uv, o);
    ASSERT_TRUE(r.isOk()) << r.status().toString();
    EXPECT_LT(r->energy, 0.9 * e0);
    EmbeddingCheck const c = checkEmbedding(p.F, uv, loop);
    EXPECT_TRUE(c.valid) << c.non_positive_faces << " flipped, " << c.boundary_intersections
                         << " boundary intersections";
  }
  // Part 2: a 40×3 strip pulled onto a locally injective arc of 1.2 turns (from 0.9 turns), so
  // its boundary overlaps without any triangle flipping: only the boundary test can stop it.
  BentStrip const strip = bentStrip();
  MatrixX3d const& V = strip.V;
  MatrixX3i const& F = strip.F;
  std::vector<int> const& loop = strip.loop;
  MatrixX2d const target = strip.arc(1.2), start = strip.arc(0.9);
  ChartObjective E = [&](MatrixX2d const& x, MatrixX2d* g) {
    MatrixX2d const d = x - target;
    if (g) *g = 2 * d;
    return d.squaredNorm();
  };
  ASSERT_TRUE(checkEmbedding(F, start, loop).valid);
  ASSERT_EQ(checkEmbedding(F, target, loop).non_positive_faces, 0);
  ASSERT_GT(countBoundaryIntersections(target, loop), 0);
  DescentOptions o;
  o.max_iterations = 500;
  MatrixX2d uv = start;
  ASSERT_TRUE(minimizeInjective(F, V, loop, E, {}, uv, o).isOk());
  EXPECT_TRUE(checkEmbedding(F, uv, loop).valid);
  // The clearance floor alone (no boundary test) stops the strip's ends before they meet: the
  // clearance, 1 at the start, ends at 1 or within rounding of it.
  o.check_boundary = false;
  MatrixX2d uv1 = start;
  ASSERT_DOUBLE_EQ(boundaryClearance(F, V, start, loop, o.min_boundary_clearance), 1.0);
  auto held = minimizeInjective(F, V, loop, E, {}, uv1, o);
  ASSERT_TRUE(held.isOk());
  EXPECT_TRUE(checkEmbedding(F, uv1, loop).valid);
  EXPECT_GT(boundaryClearance(F, V, uv1, loop, o.min_boundary_clearance), 1.0 - 1e-9);
  // Rejected steps were retried with the closing pair's vertices held (the active set), and the
  // descent still lowered the energy (this target pulls the whole strip round, so it ends near the
  // wall: 28 iterations, 2 holds, 0.76 of the start's energy when this was written).
  EXPECT_GT(held->clearance_holds, 0);
  EXPECT_LT(held->energy, 0.9 * E(start, nullptr))
      << held->iterations << " iterations, " << held->clearance_holds << " holds";
  // Without either the same descent overlaps the boundary (no triangle flips, though).
  o.min_boundary_clearance = 0;
  MatrixX2d uv2 = start;
  ASSERT_TRUE(minimizeInjective(F, V, loop, E, {}, uv2, o).isOk());
  EXPECT_EQ(checkEmbedding(F, uv2, loop).non_positive_faces, 0);
  EXPECT_GT(countBoundaryIntersections(uv2, loop), 0);
}

// boundaryClearance on the bent strip: 1 while the ends are apart; once their UV gap g is under
// fraction·sqrt(A) in 3-D units, g·s / (fraction·sqrt(A)) with s = sqrt(A / UV area) (the ends are
// 10 apart on the surface, so only the first term counts), shrinking with the gap. A narrow strip that
// is only compressed across (UV = (x, y / 2)) does not count: its sides are as close on the surface
// as their own scale says. The measure does not depend on the scale of the UVs.
TEST(BoundaryClearance, FallsBelowOneOnlyWhenDistantPartsMeetInUv) {
  BentStrip const s = bentStrip();
  double const fraction = 0.03, area = 5.0;
  EXPECT_EQ(boundaryClearance(s.F, s.V, s.arc(0.9), s.loop, fraction), 1.0);
  double previous = 1.0;
  for (double turns : {0.9985, 0.999, 0.9995}) {
    double const c = boundaryClearance(s.F, s.V, s.arc(turns), s.loop, fraction);
    double const gap = 2 * M_PI * (1 - turns);  // at radius 1: the inner corners are the closest
    double const uv_area = turns * M_PI * (1.5 * 1.5 - 1);
    double const expected = gap * std::sqrt(area / uv_area) / (fraction * std::sqrt(area));
    EXPECT_NEAR(c, expected, 0.02 * expected) << turns;
    EXPECT_LT(c, previous);
    previous = c;
  }
  // With fraction 0.3 the reach (0.3·sqrt(A) in 3-D) spans the strip's width, so the pairs across
  // it are measured, and only the second term can keep them at 1: their own scale says they are
  // as close on the surface as in UV.
  MatrixX2d squeezed = s.V.leftCols<2>();
  squeezed.col(1) *= 0.5;
  EXPECT_EQ(boundaryClearance(s.F, s.V, squeezed, s.loop, 0.3), 1.0);
  // Folded in UV instead (the strip's far end laid back over its start, 0.05 beside it): the
  // pairs across the fold are up to 10 apart on the surface, and count.
  MatrixX2d folded = s.V.leftCols<2>();
  for (int v = 0; v < folded.rows(); ++v)
    if (s.V(v, 0) > 5.0) folded.row(v) << 10.0 - s.V(v, 0), 0.55 + 0.5 - s.V(v, 1);
  EXPECT_LT(boundaryClearance(s.F, s.V, folded, s.loop, 0.3), 1.0);
  MatrixX2d const bent = s.arc(0.999);
  EXPECT_NEAR(boundaryClearance(s.F, s.V, 0.01 * bent, s.loop, fraction),
              boundaryClearance(s.F, s.V, bent, s.loop, fraction), 1e-12);
  // The pairs below a floor are reported by their endpoints: here the strip's two end edges (and
  // their neighbours), at the ends x = 0 and x = 10.
  std::vector<int> below;
  boundaryClearance(s.F, s.V, bent, s.loop, fraction, &below, 1.0);
  ASSERT_FALSE(below.empty());
  for (int v : below) EXPECT_TRUE(s.V(v, 0) < 1.0 || s.V(v, 0) > 9.0) << v;
  EXPECT_EQ(boundaryClearance(s.F, s.V, s.arc(0.9995), s.loop, 0.0), 1.0);  // disabled
}

// A fan of three triangles around vertex 0 covering 270°: its exterior angle at 0 is 90°. An energy
// that pulls the two free arms (vertices 1 and 4) onto each other closes the notch; the descent
// keeps the exterior angle at min_boundary_angle_deg (30°), and without the floor it closes to a few
// degrees (still an embedding: no flip, no boundary crossing).
TEST(MinimizeInjective, KeepsBoundaryNotchesOpenToTheMinimumAngle) {
  MatrixX3d V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0;
  MatrixX3i F(3, 3);
  F << 0, 1, 2, 0, 2, 3, 0, 3, 4;
  std::vector<int> const loop = checkDiskTopology(F, V.rows()).value();
  MatrixX2d const start = V.leftCols<2>();
  // |uv1 - uv4|^2 plus a weak barrier 1e-3 * Σ 1/area that keeps the triangles from collapsing.
  ChartObjective E = [&](MatrixX2d const& x, MatrixX2d* g) {
    double e = (x.row(1) - x.row(4)).squaredNorm();
    if (g) {
      g->setZero(x.rows(), 2);
      g->row(1) += 2 * (x.row(1) - x.row(4));
      g->row(4) -= 2 * (x.row(1) - x.row(4));
    }
    for (int f = 0; f < F.rows(); ++f) {
      Eigen::Vector2d const a = x.row(F(f, 0)), b = x.row(F(f, 1)), c = x.row(F(f, 2));
      double const area = 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
      if (!(area > 0)) return std::numeric_limits<double>::infinity();
      e += 1e-3 / area;
      if (g) {
        // d(area)/d(a, b, c) = 0.5 * perp(c - b), perp(a - c), perp(b - a) with perp(x, y) = (y, -x).
        auto perp = [](Eigen::Vector2d const& d) { return Eigen::Vector2d(d.y(), -d.x()); };
        double const w = -1e-3 / (area * area) * 0.5;
        g->row(F(f, 0)) += w * perp(c - b).transpose();
        g->row(F(f, 1)) += w * perp(a - c).transpose();
        g->row(F(f, 2)) += w * perp(b - a).transpose();
      }
    }
    return e;
  };
  auto exteriorAngleAt0 = [&](MatrixX2d const& x) {
    double sum = 0;
    for (int f = 0; f < F.rows(); ++f) {
      Eigen::Vector2d const u = x.row(F(f, 1)) - x.row(0), w = x.row(F(f, 2)) - x.row(0);
      sum += std::atan2(std::abs(u.x() * w.y() - u.y() * w.x()), u.dot(w));
    }
    return (2 * M_PI - sum) * 180 / M_PI;
  };
  ASSERT_NEAR(exteriorAngleAt0(start), 90, 1e-9);
  DescentOptions o;
  o.max_iterations = 500;
  MatrixX2d uv = start;
  ASSERT_TRUE(minimizeInjective(F, V, loop, E, {}, uv, o).isOk());
  EXPECT_TRUE(checkEmbedding(F, uv, loop).valid);
  EXPECT_GE(exteriorAngleAt0(uv), 30 - 1e-6);
  EXPECT_LT(exteriorAngleAt0(uv), 35);  // it did close as far as allowed
  o.min_boundary_angle_deg = 0;
  MatrixX2d uv2 = start;
  ASSERT_TRUE(minimizeInjective(F, V, loop, E, {}, uv2, o).isOk());
  EXPECT_TRUE(checkEmbedding(F, uv2, loop).valid);
  EXPECT_LT(exteriorAngleAt0(uv2), 10);
  // A start already below the floor is not rejected: the angle just may not shrink further.
  o.min_boundary_angle_deg = 120;
  MatrixX2d uv3 = start;
  ASSERT_TRUE(minimizeInjective(F, V, loop, E, {}, uv3, o).isOk());
  EXPECT_GE(exteriorAngleAt0(uv3), 90 - 1e-6);
}

TEST(MinimizeInjective, RejectsAnInvalidStart) {
  MatrixX3i F(1, 3);
  F << 0, 1, 2;
  MatrixX3d V(3, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  MatrixX2d uv(3, 2);
  uv << 0, 0, 0, 1, 1, 0;  // clockwise
  ChartProblem const p = makeChartProblem(F, V);
  ChartObjective E = [&](MatrixX2d const& x, MatrixX2d* g) {
    return chartEnergy(p, x, ParamMetric::kStretch, EnergyOptions{}, g);
  };
  auto r = minimizeInjective(F, V, {0, 1, 2}, E, {}, uv, DescentOptions{});
  EXPECT_FALSE(r.isOk());
}

TEST(ChartHessianProxy, IsSymmetricPositiveSemidefiniteAndUsableAsPreconditioner) {
  ChartProblem const p = param_test::loadChartProblem("nefertiti-low.glb");
  MatrixX2d uv = tutteEmbedding(p.F, p.V).value();
  EnergyOptions eo = normalizedEnergyOptions(p, uv, ParamMetric::kLinear, 0.1);
  Eigen::SparseMatrix<double> H;
  ASSERT_TRUE(chartHessianProxy(p, uv, ParamMetric::kLinear, eo, &H));
  Eigen::MatrixXd const D(H);
  EXPECT_LT((D - D.transpose()).norm(), 1e-9 * D.norm());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (D + D.transpose()));
  EXPECT_GT(es.eigenvalues().minCoeff(), -1e-9 * es.eigenvalues().maxCoeff());
  // A damped-Newton descent with it lowers the energy and keeps the embedding.
  std::vector<int> const loop = checkDiskTopology(p.F, p.V.rows()).value();
  ChartObjective E = [&](MatrixX2d const& x, MatrixX2d* g) {
    return chartEnergy(p, x, ParamMetric::kLinear, eo, g);
  };
  ChartHessian Hf = [&](MatrixX2d const& x, Eigen::SparseMatrix<double>* out) {
    return chartHessianProxy(p, x, ParamMetric::kLinear, eo, out);
  };
  double const e0 = E(uv, nullptr);
  DescentOptions o;
  o.max_iterations = 30;
  auto r = minimizeInjective(p.F, p.V, loop, E, Hf, uv, o);
  ASSERT_TRUE(r.isOk());
  EXPECT_LT(r->energy, e0);
  EXPECT_TRUE(checkEmbedding(p.F, uv, loop).valid);
}

}  // namespace
}  // namespace sigparam
