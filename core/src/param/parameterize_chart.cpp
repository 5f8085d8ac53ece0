// One-chart parameterization pipeline (paper §5; Sander et al. 2001 §4 for the stretch stage; the
// signal stage adds a fraction of stretch as in Sander et al. 2002 and paper §6).
#include "sigparam/param/parameterize_chart.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "sigparam/param/embedding.h"

namespace sigparam {
namespace {

// Scales uv so that Σ areaUV = target_area and centres its vertex mean at the origin.
MatrixX2d normalized(MatrixX2d const& uv, MatrixX3i const& F, double target_area) {
  double area = 0;
  for (int f = 0; f < F.rows(); ++f) {
    int const a = F(f, 0), b = F(f, 1), c = F(f, 2);
    area += 0.5 * ((uv(b, 0) - uv(a, 0)) * (uv(c, 1) - uv(a, 1)) -
                   (uv(b, 1) - uv(a, 1)) * (uv(c, 0) - uv(a, 0)));
  }
  MatrixX2d out = uv;
  Eigen::RowVector2d const mean = uv.colwise().mean();
  out.rowwise() -= mean;
  if (area > 0 && target_area > 0) out *= std::sqrt(target_area / area);
  return out;
}

}  // namespace

double defaultStretchFraction(ParamMetric metric) {
  switch (metric) {
    case ParamMetric::kLinear: return 0.005;
    case ParamMetric::kConstant: return 0.05;
    case ParamMetric::kStretch: return 0;
  }
  return 0;
}

double effectiveStretchFraction(ParamMetric metric, double requested) {
  if (metric == ParamMetric::kStretch) return 0;
  return requested < 0 ? defaultStretchFraction(metric) : requested;
}

Result<ChartParamResult> parameterizeChart(ChartProblem const& problem, ParamOptions const& options,
                                           ProgressCallback const& progress) {
  ParamMetric const metric = options.metric;
  if (Status s = validateChartProblem(problem, metric); !s) return s;
  if (!std::isfinite(options.stretch_fraction))
    return invalidArgument("param: stretch_fraction must be finite");
  double const lambda = effectiveStretchFraction(metric, options.stretch_fraction);
  if (options.levels < 1) return invalidArgument("param: levels must be >= 1");
  if (!(options.level_factor >= 1)) return invalidArgument("param: level_factor must be >= 1");
  int const nv = static_cast<int>(problem.V.rows());
  auto loop = checkDiskTopology(problem.F, nv);
  if (!loop) return loop.status();
  std::vector<int> const& boundary = *loop;

  ChartParamResult result;
  // 1. Initial embedding.
  MatrixX2d uv;
  bool have_start = false;
  if (options.initial_uv.rows() > 0) {
    if (options.initial_uv.rows() == nv && options.initial_uv.allFinite() &&
        checkEmbedding(problem.F, options.initial_uv, boundary).valid) {
      uv = options.initial_uv;
      have_start = true;
    } else {
      result.used_fallback = true;
    }
  }
  if (!have_start) {
    auto tutte = tutteEmbedding(problem.F, problem.V);
    if (!tutte) return tutte.status();
    uv = std::move(*tutte);
    if (!checkEmbedding(problem.F, uv, boundary).valid)
      return internalError("param: the mean-value embedding is not valid (degenerate 3-D geometry?)");
  }
  MatrixX2d last_valid = uv;
  result.initial_energy = chartMetricEnergy(problem, uv, metric);

  int const signal_levels = metric == ParamMetric::kStretch ? 0
                            : options.multilevel            ? options.levels
                                                            : 1;
  int const stages = 1 + signal_levels;
  int stage = 0;
  auto runStage = [&](EnergyOptions const& eo, ParamMetric m, int max_iterations) -> Status {
    DescentOptions d = options.descent;
    d.max_iterations = max_iterations;
    ChartObjective objective = [&](MatrixX2d const& x, MatrixX2d* g) {
      return chartEnergy(problem, x, m, eo, g);
    };
    ChartHessian hess;
    if (options.use_hessian)
      hess = [&](MatrixX2d const& x, Eigen::SparseMatrix<double>* H) {
        return chartHessianProxy(problem, x, m, eo, H);
      };
    MatrixX2d x = uv;
    auto r = minimizeInjective(problem.F, problem.V, boundary, objective, hess, x, d, progress, "param",
                               result.iterations, static_cast<double>(stage) / stages);
    ++stage;
    if (!r) {
      if (r.status().code() == StatusCode::kCancelled) return r.status();
      return Status::ok();  // keep the last valid state
    }
    result.iterations += r->iterations;
    if (checkEmbedding(problem.F, x, boundary).valid) {
      uv = std::move(x);
      last_valid = uv;
    }
    return Status::ok();
  };

  // 2. Free-boundary stretch optimization (objective normalized to 1 at the start).
  EnergyOptions stretch_eo = normalizedEnergyOptions(problem, uv, ParamMetric::kStretch, 0);
  if (Status s = runStage(stretch_eo, ParamMetric::kStretch, options.stretch_iterations); !s) return s;
  result.stretch_optimum_energy = chartMetricEnergy(problem, uv, metric);

  // 3. Signal-specialized optimization, normalized at the stretch optimum.
  EnergyOptions eo = stretch_eo;
  if (metric != ParamMetric::kStretch) {
    eo = normalizedEnergyOptions(problem, uv, metric, lambda);
    bool const flat_signal = !(result.stretch_optimum_energy > 0);
    if (!flat_signal) {
      for (int level = signal_levels - 1; level >= 0; --level) {
        EnergyOptions lo = eo;
        lo.stretch_fraction = lambda * std::pow(options.level_factor, level);
        // Intermediate levels only need to bring the chart near the next level's basin.
        int const budget = level == 0 ? options.signal_iterations
                                      : std::max(1, options.signal_iterations / 4);
        if (Status s = runStage(lo, metric, budget); !s) return s;
      }
    }
  }

  // 4. Final validation and normalization.
  if (!checkEmbedding(problem.F, uv, boundary).valid) uv = last_valid;
  if (options.normalize_scale) {
    double area3d = 0;
    for (double a : problem.area) area3d += a;
    MatrixX2d const n = normalized(uv, problem.F, area3d);
    if (checkEmbedding(problem.F, n, boundary).valid) uv = n;
  }
  if (!checkEmbedding(problem.F, uv, boundary).valid)
    return internalError("param: no valid embedding could be kept");
  result.uv = std::move(uv);
  result.energy_options = eo;
  result.objective = chartEnergy(problem, result.uv, metric, eo);
  result.energy = chartMetricEnergy(problem, result.uv, metric);
  result.stretch_energy = chartMetricEnergy(problem, result.uv, ParamMetric::kStretch);
  return result;
}

}  // namespace sigparam
