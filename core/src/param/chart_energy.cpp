// Chart energies and analytic gradients. Sources: Sander, Snyder, Gortler, Hoppe 2001 (L2 stretch);
// Sander, Gortler, Snyder, Hoppe 2002 (integrated metric tensors); the paper §4 (piecewise-linear
// metric, affine rule H̃' = Q·H̃·Qᵀ). See chart_energy.h for the formulas.
#include "sigparam/param/chart_energy.h"

#include <cassert>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "sigparam/metric/affine_rule.h"

namespace sigparam {
namespace {

using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;

// Given K = ∂e/∂Q, returns ∂e/∂J by the chain rule through Q(J).
Mat2 chainQ(Mat2 const& J, Mat3 const& K) {
  double const p = J(0, 0), q = J(0, 1), r = J(1, 0), s = J(1, 1);
  Mat2 G;
  G(0, 0) = 2 * p * K(0, 0) + 2 * r * K(0, 1) + q * K(1, 0) + s * K(1, 1);
  G(0, 1) = p * K(1, 0) + r * K(1, 1) + 2 * q * K(2, 0) + 2 * s * K(2, 1);
  G(1, 0) = 2 * p * K(0, 1) + 2 * r * K(0, 2) + q * K(1, 1) + s * K(1, 2);
  G(1, 1) = p * K(1, 1) + r * K(1, 2) + 2 * q * K(2, 1) + 2 * s * K(2, 2);
  return G;
}

// Adds the gradient of a face term with ∂φ/∂U = GU to the three vertices' rows of g.
inline void scatter(MatrixX2d& g, int v0, int v1, int v2, Mat2 const& GU, double w = 1) {
  g(v1, 0) += w * GU(0, 0);
  g(v1, 1) += w * GU(1, 0);
  g(v2, 0) += w * GU(0, 1);
  g(v2, 1) += w * GU(1, 1);
  g(v0, 0) -= w * (GU(0, 0) + GU(0, 1));
  g(v0, 1) -= w * (GU(1, 0) + GU(1, 1));
}

// Gradient with respect to U (2×2) of the face term φ = c_sig·sig_f(U) + c_s·s_f(U); false if det U <= 0.
bool faceTermGradient(ChartProblem const& problem, int f, ParamMetric metric, Mat2 const& U,
                      double c_sig, double c_s, Mat2* GU) {
  Mat3 const& W = welsumWeights();
  double const d = U.determinant();
  if (!(d > 0)) return false;
  Mat2 cof;
  cof << U(1, 1), -U(1, 0), -U(0, 1), U(0, 0);
  Mat2 const Uinv_t = cof / d;
  Mat2 const J = problem.X[f] * Uinv_t.transpose();
  Mat2 G = (2 * c_s * problem.area[f]) * J;
  if (metric == ParamMetric::kConstant) {
    Mat2 const& M = problem.imt[f];
    G += c_sig * (M * J + M.transpose() * J);
  } else if (metric == ParamMetric::kLinear) {
    Mat3 const Q = hessianTransform(J);
    Mat3 const& H = problem.htilde[f];
    Mat3 const K = 0.25 * (W * Q * H + W * Q * H.transpose());
    G += c_sig * chainQ(J, K);
  }
  *GU = -J.transpose() * G * Uinv_t;
  return true;
}

}  // namespace

double chartEnergy(ChartProblem const& problem, MatrixX2d const& uv, ParamMetric metric,
                   EnergyOptions const& options, MatrixX2d* gradient, EnergyTerms* terms) {
  int const nf = static_cast<int>(problem.F.rows());
  int const nv = static_cast<int>(uv.rows());
  assert(uv.rows() == problem.V.rows());
  bool const want_signal = metric != ParamMetric::kStretch;
  bool const want_stretch = metric == ParamMetric::kStretch || options.stretch_fraction != 0;
  assert(!(metric == ParamMetric::kLinear) || static_cast<int>(problem.htilde.size()) == nf);
  assert(!(metric == ParamMetric::kConstant) || static_cast<int>(problem.imt.size()) == nf);
  Mat3 const& W = welsumWeights();

  double sum_area = 0, sum_stretch = 0, sum_signal = 0;
  MatrixX2d g_area, g_stretch, g_signal;
  if (gradient) {
    g_area.setZero(nv, 2);
    if (want_stretch) g_stretch.setZero(nv, 2);
    if (want_signal) g_signal.setZero(nv, 2);
  }
  double const inf = std::numeric_limits<double>::infinity();
  for (int f = 0; f < nf; ++f) {
    int const v0 = problem.F(f, 0), v1 = problem.F(f, 1), v2 = problem.F(f, 2);
    Mat2 U;
    U << uv(v1, 0) - uv(v0, 0), uv(v2, 0) - uv(v0, 0),  //
        uv(v1, 1) - uv(v0, 1), uv(v2, 1) - uv(v0, 1);
    double const d = U(0, 0) * U(1, 1) - U(0, 1) * U(1, 0);
    if (!(d > 0)) {
      if (terms) *terms = EnergyTerms{inf, inf, inf, 0};
      return inf;
    }
    Mat2 cof;  // cofactor matrix = d·U⁻ᵀ
    cof << U(1, 1), -U(1, 0), -U(0, 1), U(0, 0);
    Mat2 const Uinv_t = cof / d;        // U⁻ᵀ
    Mat2 const J = problem.X[f] * Uinv_t.transpose();
    sum_area += 0.5 * d;
    if (gradient) scatter(g_area, v0, v1, v2, 0.5 * cof);
    if (want_stretch) {
      double const A = problem.area[f];
      sum_stretch += A * J.squaredNorm();
      if (gradient) {
        Mat2 const G = 2 * A * J;                            // ∂/∂J
        scatter(g_stretch, v0, v1, v2, -J.transpose() * G * Uinv_t);
      }
    }
    if (metric == ParamMetric::kConstant) {
      Mat2 const& M = problem.imt[f];
      Mat2 const MJ = M * J;
      sum_signal += (J.transpose() * MJ).trace();
      if (gradient) {
        Mat2 const G = MJ + M.transpose() * J;  // = 2·M·J for symmetric M
        scatter(g_signal, v0, v1, v2, -J.transpose() * G * Uinv_t);
      }
    } else if (metric == ParamMetric::kLinear) {
      Mat3 const Q = hessianTransform(J);
      Mat3 const& H = problem.htilde[f];
      Mat3 const QH = Q * H;
      sum_signal += 0.25 * (W * QH * Q.transpose()).trace();
      if (gradient) {
        // ∂/∂Q ¼·tr(W·Q·H·Qᵀ) = ¼·(W·Q·H + Wᵀ·Q·Hᵀ); W symmetric, H symmetric in exact arithmetic.
        Mat3 const K = 0.25 * (W * QH + W * Q * H.transpose());
        Mat2 const G = chainQ(J, K);
        scatter(g_signal, v0, v1, v2, -J.transpose() * G * Uinv_t);
      }
    }
  }

  double E_stretch = 0, E_signal = 0;
  if (want_stretch) E_stretch = sum_stretch * sum_area;
  if (metric == ParamMetric::kConstant) E_signal = sum_signal * sum_area;
  if (metric == ParamMetric::kLinear) E_signal = sum_signal * sum_area * sum_area;

  double objective;
  double w_stretch, w_signal = 0;
  if (metric == ParamMetric::kStretch) {
    w_stretch = 1 / options.stretch_reference;
  } else {
    w_signal = 1 / options.signal_reference;
    w_stretch = options.stretch_fraction / options.stretch_reference;
  }
  objective = w_signal * E_signal + (want_stretch ? w_stretch * E_stretch : 0);

  if (gradient) {
    gradient->setZero(nv, 2);
    if (want_stretch) {
      // ∇(S·A) = A·∇S + S·∇A
      *gradient += (w_stretch * sum_area) * g_stretch + (w_stretch * sum_stretch) * g_area;
    }
    if (metric == ParamMetric::kConstant) {
      *gradient += (w_signal * sum_area) * g_signal + (w_signal * sum_signal) * g_area;
    } else if (metric == ParamMetric::kLinear) {
      // ∇(R·A²) = A²·∇R + 2·R·A·∇A
      *gradient += (w_signal * sum_area * sum_area) * g_signal +
                   (2 * w_signal * sum_signal * sum_area) * g_area;
    }
  }
  if (terms) *terms = EnergyTerms{E_signal, E_stretch, objective, sum_area};
  return objective;
}

double chartMetricEnergy(ChartProblem const& problem, MatrixX2d const& uv, ParamMetric metric) {
  EnergyTerms t;
  chartEnergy(problem, uv, metric, EnergyOptions{}, nullptr, &t);
  return metric == ParamMetric::kStretch ? t.stretch : t.signal;
}

EnergyOptions normalizedEnergyOptions(ChartProblem const& problem, MatrixX2d const& reference_uv,
                                      ParamMetric metric, double stretch_fraction) {
  EnergyOptions o;
  o.stretch_fraction = stretch_fraction;
  EnergyOptions raw;
  raw.stretch_fraction = 1;  // make chartEnergy compute both terms
  EnergyTerms t;
  chartEnergy(problem, reference_uv, metric, raw, nullptr, &t);
  if (std::isfinite(t.stretch) && t.stretch > 0) o.stretch_reference = t.stretch;
  if (std::isfinite(t.signal) && t.signal > 0) o.signal_reference = t.signal;
  return o;
}

bool chartHessianProxy(ChartProblem const& problem, MatrixX2d const& uv, ParamMetric metric,
                       EnergyOptions const& options, Eigen::SparseMatrix<double>* H) {
  int const nf = static_cast<int>(problem.F.rows());
  int const nv = static_cast<int>(uv.rows());
  EnergyTerms t;
  chartEnergy(problem, uv, metric, options, nullptr, &t);
  double const A = t.uv_area;
  if (!(A > 0) || !std::isfinite(t.objective)) return false;
  double c_sig = 0, c_s;
  if (metric == ParamMetric::kStretch) {
    c_s = A / options.stretch_reference;
  } else {
    c_s = options.stretch_fraction * A / options.stretch_reference;
    c_sig = (metric == ParamMetric::kLinear ? A * A : A) / options.signal_reference;
  }
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<size_t>(nf) * 36 + 2 * nv);
  // D maps the six vertex coordinates (u0x,u0y,u1x,u1y,u2x,u2y) to vec(U) = (U00, U10, U01, U11).
  Eigen::Matrix<double, 4, 6> D;
  D << -1, 0, 1, 0, 0, 0,  //
      0, -1, 0, 1, 0, 0,   //
      -1, 0, 0, 0, 1, 0,   //
      0, -1, 0, 0, 0, 1;
  double diag_sum = 0;
  for (int f = 0; f < nf; ++f) {
    int const v[3] = {problem.F(f, 0), problem.F(f, 1), problem.F(f, 2)};
    Mat2 U;
    U << uv(v[1], 0) - uv(v[0], 0), uv(v[2], 0) - uv(v[0], 0),  //
        uv(v[1], 1) - uv(v[0], 1), uv(v[2], 1) - uv(v[0], 1);
    double const d = U.determinant();
    double const longest = std::max({U.col(0).norm(), U.col(1).norm(), (U.col(1) - U.col(0)).norm()});
    double const h = 1e-4 * d / longest;  // changes det U by at most ~2e-4 relative
    Eigen::Matrix4d H4;
    bool ok = true;
    for (int j = 0; j < 4 && ok; ++j) {
      Mat2 Up = U, Um = U;
      Up(j % 2, j / 2) += h;  // vec(U) index j = (row j%2, column j/2)
      Um(j % 2, j / 2) -= h;
      Mat2 gp, gm;
      ok = faceTermGradient(problem, f, metric, Up, c_sig, c_s, &gp) &&
           faceTermGradient(problem, f, metric, Um, c_sig, c_s, &gm);
      Mat2 const col = (gp - gm) / (2 * h);
      H4.col(j) << col(0, 0), col(1, 0), col(0, 1), col(1, 1);
    }
    if (!ok) continue;
    H4 = (0.5 * (H4 + H4.transpose())).eval();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(H4);
    Eigen::Vector4d lam = es.eigenvalues().cwiseMax(0.0);
    Eigen::Matrix4d const P = es.eigenvectors() * lam.asDiagonal() * es.eigenvectors().transpose();
    Eigen::Matrix<double, 6, 6> const H6 = D.transpose() * P * D;
    for (int a = 0; a < 6; ++a) {
      diag_sum += H6(a, a);
      for (int b = 0; b < 6; ++b)
        trip.emplace_back(2 * v[a / 2] + a % 2, 2 * v[b / 2] + b % 2, H6(a, b));
    }
  }
  double const eps = 1e-9 * diag_sum / std::max(1, 2 * nv) + 1e-300;
  for (int i = 0; i < 2 * nv; ++i) trip.emplace_back(i, i, eps);
  H->resize(2 * nv, 2 * nv);
  H->setFromTriplets(trip.begin(), trip.end());
  return diag_sum > 0 && std::isfinite(diag_sum);
}

}  // namespace sigparam
