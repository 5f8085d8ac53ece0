#include "sigparam/param/chart_problem.h"

#include <cmath>
#include <string>

namespace sigparam {

char const* paramMetricName(ParamMetric metric) {
  switch (metric) {
    case ParamMetric::kStretch: return "stretch";
    case ParamMetric::kConstant: return "constant";
    case ParamMetric::kLinear: return "linear";
  }
  return "unknown";
}

Status validateChartProblem(ChartProblem const& p, ParamMetric metric) {
  int const nf = static_cast<int>(p.F.rows());
  int const nv = static_cast<int>(p.V.rows());
  if (nf == 0) return invalidArgument("chart: no faces");
  if (nv < 3) return invalidArgument("chart: fewer than 3 vertices");
  if (!p.V.allFinite()) return invalidArgument("chart: V has a non-finite coordinate");
  if (static_cast<int>(p.X.size()) != nf) return invalidArgument("chart: X must have one entry per face");
  if (static_cast<int>(p.area.size()) != nf)
    return invalidArgument("chart: area must have one entry per face");
  if (metric == ParamMetric::kLinear && static_cast<int>(p.htilde.size()) != nf)
    return invalidArgument("chart: htilde must have one entry per face for the linear metric");
  if (metric == ParamMetric::kConstant && static_cast<int>(p.imt.size()) != nf)
    return invalidArgument("chart: imt must have one entry per face for the constant metric");
  std::vector<char> used(nv, 0);
  for (int f = 0; f < nf; ++f) {
    for (int i = 0; i < 3; ++i) {
      int const v = p.F(f, i);
      if (v < 0 || v >= nv)
        return invalidArgument("chart: face " + std::to_string(f) + " has vertex index out of range");
      used[v] = 1;
    }
    if (p.F(f, 0) == p.F(f, 1) || p.F(f, 1) == p.F(f, 2) || p.F(f, 0) == p.F(f, 2))
      return invalidArgument("chart: face " + std::to_string(f) + " repeats a vertex");
    if (!p.X[f].allFinite() || !(p.X[f].determinant() > 0))
      return invalidArgument("chart: face " + std::to_string(f) +
                             " has a non-finite or non-positively oriented frame X (det X <= 0)");
    if (!std::isfinite(p.area[f]) || !(p.area[f] > 0))
      return invalidArgument("chart: face " + std::to_string(f) + " has non-positive area");
    if (metric == ParamMetric::kLinear && !p.htilde[f].allFinite())
      return invalidArgument("chart: face " + std::to_string(f) + " has a non-finite htilde");
    if (metric == ParamMetric::kConstant && !p.imt[f].allFinite())
      return invalidArgument("chart: face " + std::to_string(f) + " has a non-finite imt");
  }
  for (int v = 0; v < nv; ++v)
    if (!used[v]) return invalidArgument("chart: vertex " + std::to_string(v) + " is not used by a face");
  return Status::ok();
}

ChartProblem makeChartProblem(MatrixX3i const& F, MatrixX3d const& V) {
  ChartProblem p;
  p.F = F;
  p.V = V;
  int const nf = static_cast<int>(F.rows());
  p.X.resize(nf);
  p.area.resize(nf);
  for (int f = 0; f < nf; ++f) {
    Eigen::Vector3d const p0 = V.row(F(f, 0)).transpose();
    Eigen::Vector3d const e1 = V.row(F(f, 1)).transpose() - p0;
    Eigen::Vector3d const e2 = V.row(F(f, 2)).transpose() - p0;
    double const l1 = e1.norm();
    Eigen::Vector3d const d1 = l1 > 0 ? Eigen::Vector3d(e1 / l1) : Eigen::Vector3d::UnitX();
    double const a = e2.dot(d1);
    double const b = (e2 - a * d1).norm();
    Eigen::Matrix2d X;
    X << l1, a, 0, b;
    p.X[f] = X;
    p.area[f] = 0.5 * e1.cross(e2).norm();
  }
  return p;
}

}  // namespace sigparam
