// Injectivity-preserving L-BFGS for chart parameterization.
// Step bound: Smith & Schaefer, "Bijective parameterization with free boundaries", SIGGRAPH 2015 (§4:
// the first step length at which a triangle's signed area vanishes is the smallest positive root of a
// quadratic). L-BFGS two-loop recursion: Nocedal & Wright, Numerical Optimization, Alg. 7.4.
#include "sigparam/param/injective_descent.h"

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>

#include "sigparam/param/embedding.h"

namespace sigparam {
namespace {

constexpr double kPi = 3.14159265358979323846;

using Vec = Eigen::VectorXd;

// Smallest positive root of d + c1·t + c2·t² (d > 0), or +inf.
double firstRoot(double d, double c1, double c2) {
  double const inf = std::numeric_limits<double>::infinity();
  double const scale = std::abs(c1) + std::sqrt(std::abs(c2 * d));
  if (std::abs(c2) <= 1e-14 * (scale * scale / std::max(d, 1e-300))) {
    return c1 < 0 ? -d / c1 : inf;
  }
  double const disc = c1 * c1 - 4 * c2 * d;
  if (disc < 0) return inf;  // only possible with c2 > 0: the determinant stays positive
  double const sq = std::sqrt(disc);
  double const q = -0.5 * (c1 + (c1 >= 0 ? sq : -sq));
  double best = inf;
  if (q != 0) {
    double const r1 = q / c2, r2 = d / q;
    if (r1 > 0) best = std::min(best, r1);
    if (r2 > 0) best = std::min(best, r2);
  }
  return best;
}

// Clamped cotangent Laplacian of the 3-D mesh plus a small diagonal shift: an SPD preconditioner whose
// structure matches the stretch Hessian near an isometry.
Eigen::SparseMatrix<double> preconditionerMatrix(MatrixX3i const& F, MatrixX3d const& V) {
  int const nv = static_cast<int>(V.rows());
  int const nf = static_cast<int>(F.rows());
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<size_t>(nf) * 12);
  std::vector<double> diag(nv, 0);
  for (int f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c) {
      int const i = F(f, c), j = F(f, (c + 1) % 3), k = F(f, (c + 2) % 3);
      // angle at k, opposite edge i-j
      Eigen::Vector3d const e1 = (V.row(i) - V.row(k)).transpose();
      Eigen::Vector3d const e2 = (V.row(j) - V.row(k)).transpose();
      double const cr = e1.cross(e2).norm();
      double cot = cr > 0 ? e1.dot(e2) / cr : 0;
      if (!std::isfinite(cot)) cot = 0;
      double const w = std::max(0.5 * cot, 0.05);
      trip.emplace_back(i, j, -w);
      trip.emplace_back(j, i, -w);
      diag[i] += w;
      diag[j] += w;
    }
  double mean = 0;
  for (double d : diag) mean += d;
  mean /= std::max(nv, 1);
  for (int v = 0; v < nv; ++v) trip.emplace_back(v, v, diag[v] + 1e-6 * mean);
  Eigen::SparseMatrix<double> L(nv, nv);
  L.setFromTriplets(trip.begin(), trip.end());
  return L;
}

}  // namespace

double maxInjectiveStep(MatrixX3i const& F, MatrixX2d const& uv, MatrixX2d const& dir) {
  double best = std::numeric_limits<double>::infinity();
  int const nf = static_cast<int>(F.rows());
  for (int f = 0; f < nf; ++f) {
    int const v0 = F(f, 0), v1 = F(f, 1), v2 = F(f, 2);
    double const a = uv(v1, 0) - uv(v0, 0), b = uv(v2, 0) - uv(v0, 0);
    double const c = uv(v1, 1) - uv(v0, 1), d = uv(v2, 1) - uv(v0, 1);
    double const A = dir(v1, 0) - dir(v0, 0), B = dir(v2, 0) - dir(v0, 0);
    double const C = dir(v1, 1) - dir(v0, 1), D = dir(v2, 1) - dir(v0, 1);
    double const det = a * d - b * c;
    double const c1 = a * D + A * d - b * C - B * c;
    double const c2 = A * D - B * C;
    if (!(det > 0)) return 0;
    best = std::min(best, firstRoot(det, c1, c2));
  }
  return best;
}

Result<DescentResult> minimizeInjective(MatrixX3i const& F, MatrixX3d const& V,
                                        std::vector<int> const& boundary,
                                        ChartObjective const& energy, ChartHessian const& hessian,
                                        MatrixX2d& uv,
                                        DescentOptions const& opt, ProgressCallback const& progress,
                                        std::string const& stage, int iteration_offset,
                                        double fraction) {
  int const nv = static_cast<int>(uv.rows());
  int const n = 2 * nv;
  DescentResult result;
  MatrixX2d grad(nv, 2), grad_new(nv, 2), x_new(nv, 2), dir(nv, 2);
  double E = energy(uv, &grad);
  if (!std::isfinite(E)) return internalError("minimizeInjective: the start is not a valid embedding");
  result.energy = E;

  // Exterior angles at the boundary vertices: 2π minus the sum of the UV corner angles there.
  std::vector<int> boundary_slot(size_t(nv), -1);
  for (size_t i = 0; i < boundary.size(); ++i) boundary_slot[size_t(boundary[i])] = int(i);
  std::vector<std::array<int, 3>> boundary_corners;  // (slot, face, corner)
  for (int f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (boundary_slot[size_t(F(f, k))] >= 0) boundary_corners.push_back({boundary_slot[size_t(F(f, k))], f, k});
    }
  }
  auto exteriorAngles = [&](MatrixX2d const& x, std::vector<double>& ext) {
    ext.assign(boundary.size(), 2 * kPi);
    for (auto const& [slot, f, k] : boundary_corners) {
      Eigen::Vector2d const a = x.row(F(f, k)).transpose();
      Eigen::Vector2d const b = x.row(F(f, (k + 1) % 3)).transpose() - a;
      Eigen::Vector2d const c = x.row(F(f, (k + 2) % 3)).transpose() - a;
      ext[size_t(slot)] -= std::atan2(std::abs(b.x() * c.y() - b.y() * c.x()), b.dot(c));
    }
  };
  double const min_angle = opt.min_boundary_angle_deg * kPi / 180;
  std::vector<double> angle_floor, angle_trial;
  bool const check_angles = min_angle > 0 && !boundary.empty();
  if (check_angles) {
    exteriorAngles(uv, angle_floor);
    for (double& a : angle_floor) a = std::min(a, min_angle) - 1e-9;
  }
  auto anglesHold = [&](MatrixX2d const& x) {
    if (!check_angles) return true;
    exteriorAngles(x, angle_trial);
    for (size_t i = 0; i < angle_trial.size(); ++i) {
      if (angle_trial[i] < angle_floor[i]) return false;
    }
    return true;
  };

  // Boundary clearance: a step may not lower it while it is below 1. `clearance` is the accepted
  // state's, set at the start of each iteration.
  bool const check_clearance = opt.min_boundary_clearance > 0 && boundary.size() >= 4;
  double clearance = 1.0;
  double clearance_trial = 1.0;
  std::vector<int> closing;  // vertices of the pairs a rejected trial step brought too close
  // Trial steps are measured with the accepted state's scale: a step that grows the chart does not
  // close a gap by that alone, and holding a pair's vertices then keeps that pair where it is.
  ClearanceFrame clearance_frame;
  auto clearanceHolds = [&](MatrixX2d const& x) {
    if (!check_clearance) return true;
    double const floor = std::min(1.0, clearance) - 1e-12;
    clearance_trial = boundaryClearance(F, V, x, boundary, opt.min_boundary_clearance, &closing, floor,
                                        &clearance_frame);
    return clearance_trial >= floor;
  };

  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;       // Laplacian, per coordinate
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> hess_ldlt;  // Hessian proxy, interleaved
  bool precondition = opt.precondition && !hessian;
  if (precondition) {
    ldlt.compute(preconditionerMatrix(F, V));
    if (ldlt.info() != Eigen::Success) precondition = false;
  }
  bool have_hessian = false;
  Eigen::SparseMatrix<double> Hs;
  // Levenberg–Marquardt damping of the Hessian proxy, relative to its mean diagonal: grows when the
  // step had to be cut far below the (quasi-)Newton step, shrinks when full steps are accepted.
  double mu = 1e-2;
  bool hessian_stale = true;
  auto refreshHessian = [&]() {
    have_hessian = false;
    if (hessian_stale) {
      if (!hessian || !hessian(uv, &Hs)) return;
      hessian_stale = false;
    }
    double const mean_diag = Hs.diagonal().sum() / std::max<Eigen::Index>(1, Hs.rows());
    Eigen::SparseMatrix<double> I(Hs.rows(), Hs.cols());
    I.setIdentity();
    Eigen::SparseMatrix<double> const Hd = Hs + (mu * mean_diag) * I;
    if (hess_ldlt.rows() == 0) hess_ldlt.analyzePattern(Hd);
    hess_ldlt.factorize(Hd);
    have_hessian = hess_ldlt.info() == Eigen::Success;
  };
  // Applies M⁻¹ to a #V by 2 field.
  Eigen::MatrixXd tmp(nv, 2);
  auto applyPrecond = [&](MatrixX2d const& g) -> MatrixX2d {
    if (have_hessian) {
      MatrixX2d r(nv, 2);
      Eigen::Map<Vec>(r.data(), n) = hess_ldlt.solve(Eigen::Map<Vec const>(g.data(), n));
      return r;
    }
    if (!precondition) return g;
    tmp = g;
    Eigen::MatrixXd const r = ldlt.solve(tmp);
    return r;
  };
  auto flat = [n](MatrixX2d& m) { return Eigen::Map<Vec>(m.data(), n); };
  auto cflat = [n](MatrixX2d const& m) { return Eigen::Map<Vec const>(m.data(), n); };

  // Characteristic size of the chart, for the very first step length.
  double const extent = std::max(
      (uv.colwise().maxCoeff() - uv.colwise().minCoeff()).maxCoeff(), 1e-300);

  std::deque<Vec> S, Y;
  std::deque<double> rho;
  std::deque<double> decreases;
  for (int it = 0; it < opt.max_iterations; ++it) {
    if (hessian && opt.hessian_period > 0 && it % opt.hessian_period == 0) {
      hessian_stale = true;
      refreshHessian();
    }
    // Two-loop recursion: dir = −H·grad with H0 = γ·M⁻¹.
    Vec q = cflat(grad);
    int const m = static_cast<int>(S.size());
    std::vector<double> alpha(m);
    for (int i = m - 1; i >= 0; --i) {
      alpha[i] = rho[i] * S[i].dot(q);
      q -= alpha[i] * Y[i];
    }
    MatrixX2d qm(nv, 2);
    flat(qm) = q;
    MatrixX2d r = applyPrecond(qm);
    Vec rv = cflat(r);
    if (m > 0 && !have_hessian) {
      MatrixX2d ym(nv, 2);
      flat(ym) = Y[m - 1];
      MatrixX2d const my = applyPrecond(ym);
      double const gamma = S[m - 1].dot(Y[m - 1]) / Y[m - 1].dot(cflat(my));
      rv *= gamma;
    }
    for (int i = 0; i < m; ++i) {
      double const beta = rho[i] * Y[i].dot(rv);
      rv += (alpha[i] - beta) * S[i];
    }
    flat(dir) = -rv;
    double slope = cflat(grad).dot(cflat(dir));
    if (!(slope < 0)) {
      // Not a descent direction: restart from the preconditioned gradient.
      S.clear(); Y.clear(); rho.clear();
      dir = -applyPrecond(grad);
      slope = cflat(grad).dot(cflat(dir));
      if (!(slope < 0)) break;  // zero gradient: converged
    }
    double t = 1;
    if (S.empty() && !have_hessian) {
      double const dmax = dir.cwiseAbs().maxCoeff();
      if (dmax > 0) t = 0.02 * extent / dmax;  // first step: move vertices ~2% of the chart extent
    }
    double const tmax = maxInjectiveStep(F, uv, dir);
    t = std::min(t, opt.step_fraction * tmax);
    bool accepted = false;
    double E_new = E;
    int freezes = 0;  // clearance active-set retries of this iteration
    constexpr int kMaxFreezes = 8;
    if (check_clearance) {
      clearance_frame = clearanceFrame(F, V, uv);
      // The accepted state's clearance, in the same frame the trials use.
      clearance = boundaryClearance(F, V, uv, boundary, opt.min_boundary_clearance, nullptr, 1.0,
                                    &clearance_frame);
    }
    for (int k = 0; k < opt.max_backtracks && t > 0; ++k, t *= 0.5) {
      x_new = uv + t * dir;
      if (!anglesHold(x_new)) continue;  // cheap, before the energy
      E_new = energy(x_new, &grad_new);
      if (!std::isfinite(E_new) || E_new > E + opt.armijo * t * slope) continue;
      if (opt.check_boundary && countBoundaryIntersections(x_new, boundary, 1) > 0) continue;
      if (!clearanceHolds(x_new)) {
        // Hold the vertices that close the gap and retry the same step length with the rest of the
        // direction (an active set): the chart goes on descending instead of ending at the wall.
        bool moved = false;  // does the direction still move a vertex of a closing pair?
        for (int v : closing) moved = moved || !dir.row(v).isZero(0.0);
        if (freezes < kMaxFreezes && moved) {
          ++freezes;
          ++result.clearance_holds;
          for (int v : closing) dir.row(v).setZero();
          slope = cflat(grad).dot(cflat(dir));
          if (!(slope < 0)) break;
          // The new direction has its own inversion-free bound; the loop halves t again.
          t = 2 * std::min(t, opt.step_fraction * maxInjectiveStep(F, uv, dir));
        }
        continue;
      }
      accepted = true;
      break;
    }
    if (hessian) {
      double const old_mu = mu;
      if (!accepted || t < 0.1) mu = std::min(mu * 8, 1e6);
      else if (t >= 1) mu = std::max(mu / 4, 1e-8);
      else if (t < 0.5) mu = std::min(mu * 2, 1e6);
      if (mu != old_mu && (opt.hessian_period != 1)) refreshHessian();  // refactor with the new damping
    }
    if (!accepted) {
      if (!S.empty() || (hessian && mu < 1e6)) {  // retry from a fresh memory / stronger damping
        S.clear(); Y.clear(); rho.clear();
        continue;
      }
      break;  // no valid decrease possible along the preconditioned gradient: done
    }
    Vec s = cflat(x_new) - cflat(uv);
    Vec y = cflat(grad_new) - cflat(grad);
    double const sy = s.dot(y);
    if (sy > 1e-12 * s.norm() * y.norm()) {
      S.push_back(std::move(s));
      Y.push_back(std::move(y));
      rho.push_back(1 / sy);
      if (static_cast<int>(S.size()) > opt.memory) {
        S.pop_front(); Y.pop_front(); rho.pop_front();
      }
    }
    double const rel = (E - E_new) / std::max(std::abs(E), 1e-300);
    uv.swap(x_new);
    grad.swap(grad_new);
    E = E_new;
    result.energy = E;
    ++result.iterations;
    Progress p;
    p.stage = stage;
    p.fraction = fraction;
    p.iteration = iteration_offset + result.iterations;
    p.energy = E;
    if (!report(progress, p)) return cancelled("parameterization cancelled");
    decreases.push_back(rel);
    if (static_cast<int>(decreases.size()) > opt.window) decreases.pop_front();
    if (static_cast<int>(decreases.size()) == opt.window) {
      double mean = 0;
      for (double d : decreases) mean += d;
      if (mean / opt.window < opt.relative_tolerance) break;
    }
  }
  return result;
}

}  // namespace sigparam
