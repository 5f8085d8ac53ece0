// One-chart parameterization pipeline (paper §5; Sander et al. 2001 §4 for the stretch stage; the
// signal stage adds a fraction of stretch as in Sander et al. 2002 and paper §6).
#include "sigparam/param/parameterize_chart.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "sigparam/param/chart_hierarchy.h"
#include "sigparam/param/embedding.h"
#include "sigparam/param/injective_descent.h"
#include "sigparam/metric/affine_rule.h"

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

// One face's share of a normalized objective: c_sig·signal + c_s·stretch at the texture triangle
// (a, b, c); +infinity when it is not counter-clockwise.
double faceObjective(ChartProblem const& p, int f, ParamMetric metric, double c_sig, double c_s,
                     Eigen::Vector2d const& a, Eigen::Vector2d const& b, Eigen::Vector2d const& c) {
  Eigen::Matrix2d U;
  U.col(0) = b - a;
  U.col(1) = c - a;
  if (!(U.determinant() > 0)) return std::numeric_limits<double>::infinity();
  Eigen::Matrix2d const J = textureToCanonical(p.X[f], U);
  double e = c_s * p.area[f] * J.squaredNorm();
  if (metric == ParamMetric::kLinear) e += c_sig * faceLinearError(p.htilde[f], J);
  if (metric == ParamMetric::kConstant) e += c_sig * (J.transpose() * p.imt[f] * J).trace();
  return e;
}

// After a prolongation a few triangles (across a coarse edge where the coarse map bends, or at the
// outline) can be thin enough to hold most of the objective, and they would hold the descent's steps
// back. Each vertex of a triangle whose share is over 100 times the median moves, in index order, by
// up to 20 steps of a descent of its own triangles' shares (central-difference gradient, backtracking,
// never flipping one of them): Sander et al. 2001's vertex-by-vertex optimization, for those
// vertices only. Boundary vertices stay: with the chart's UV area held, moving one outward always
// lowers its triangles' shares.
void relaxHotSpots(ChartProblem const& p, std::vector<int> const& boundary, MatrixX2d& x,
                   ParamMetric metric, EnergyOptions const& eo) {
  int const nf = static_cast<int>(p.F.rows());
  int const nv = static_cast<int>(x.rows());
  EnergyTerms t;
  chartEnergy(p, x, metric, eo, nullptr, &t);
  double const A = t.uv_area;
  if (!(A > 0) || !std::isfinite(A)) return;
  double const c_sig = (metric == ParamMetric::kLinear ? A * A : A) / eo.signal_reference;
  double const c_s = eo.stretch_fraction * A / eo.stretch_reference;
  auto vert = [&](int v) { return Eigen::Vector2d(x(v, 0), x(v, 1)); };
  auto share = [&](int f) {
    return faceObjective(p, f, metric, c_sig, c_s, vert(p.F(f, 0)), vert(p.F(f, 1)), vert(p.F(f, 2)));
  };
  std::vector<double> phi(nf);
  for (int f = 0; f < nf; ++f) phi[f] = share(f);
  std::vector<double> sorted = phi;
  std::nth_element(sorted.begin(), sorted.begin() + nf / 2, sorted.end());
  double const median = sorted[nf / 2];
  if (!(median > 0) || !std::isfinite(median)) return;
  std::vector<int> hot;
  for (int f = 0; f < nf; ++f)
    if (!(phi[f] <= 100 * median))
      for (int c = 0; c < 3; ++c) hot.push_back(p.F(f, c));
  if (hot.empty()) return;
  std::sort(hot.begin(), hot.end());
  hot.erase(std::unique(hot.begin(), hot.end()), hot.end());
  std::vector<char> on_boundary(nv, 0);
  for (int v : boundary) on_boundary[v] = 1;
  hot.erase(std::remove_if(hot.begin(), hot.end(), [&](int v) { return on_boundary[v] != 0; }),
            hot.end());
  std::vector<std::vector<int>> faces(nv);
  for (int f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c) faces[p.F(f, c)].push_back(f);
  for (int v : hot) {
    auto local = [&](Eigen::Vector2d const& q) {
      Eigen::Vector2d const keep = vert(v);
      x(v, 0) = q.x();
      x(v, 1) = q.y();
      double e = 0;
      for (int f : faces[v]) e += share(f);
      x(v, 0) = keep.x();
      x(v, 1) = keep.y();
      return e;
    };
    double scale = 0;
    for (int f : faces[v])
      for (int c = 0; c < 3; ++c) scale = std::max(scale, (vert(p.F(f, c)) - vert(v)).norm());
    if (!(scale > 0)) continue;
    Eigen::Vector2d q = vert(v);
    double e = local(q);
    if (!std::isfinite(e)) continue;
    for (int it = 0; it < 20; ++it) {
      double const h = 1e-6 * scale;
      Eigen::Vector2d g(local(q + Eigen::Vector2d(h, 0)) - local(q - Eigen::Vector2d(h, 0)),
                        local(q + Eigen::Vector2d(0, h)) - local(q - Eigen::Vector2d(0, h)));
      g /= 2 * h;
      if (!g.allFinite() || !(g.norm() > 0)) break;
      Eigen::Vector2d const d = -g / g.norm();
      bool moved = false;
      for (double step = 0.25 * scale; step > 1e-9 * scale; step *= 0.5) {
        double const en = local(q + step * d);
        if (en < e) {
          q += step * d;
          e = en;
          moved = true;
          break;
        }
      }
      if (!moved) break;
    }
    x(v, 0) = q.x();
    x(v, 1) = q.y();
  }
}

// The point of the segment start → target nearest target that is still a valid embedding: target
// itself when it is one, else the largest step before a triangle inverts (of which 0.9 is taken), halved
// while the boundary intersects itself; start when nothing else is valid.
MatrixX2d injectiveBlend(MatrixX3i const& F, std::vector<int> const& boundary, MatrixX2d const& start,
                         MatrixX2d const& target) {
  if (target.allFinite() && checkEmbedding(F, target, boundary).valid) return target;
  MatrixX2d const dir = target - start;
  if (!dir.allFinite()) return start;
  double t = std::min(1.0, 0.9 * maxInjectiveStep(F, start, dir));
  for (int i = 0; i < 30 && t > 1e-6; ++i, t *= 0.5) {
    MatrixX2d const x = start + t * dir;
    if (checkEmbedding(F, x, boundary).valid) return x;
  }
  return start;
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
  if (!(options.hierarchy_step >= 0 && options.hierarchy_step <= 1))
    return invalidArgument("param: hierarchy_step must be in [0, 1]");
  if (options.hierarchy_min_faces > 0 &&
      !(options.hierarchy.ratio > 1 && std::isfinite(options.hierarchy.ratio) &&
        options.hierarchy.coarsest_vertices >= 3))
    return invalidArgument("param: the hierarchy needs ratio > 1 and coarsest_vertices >= 3");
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
  bool const hierarchical = metric != ParamMetric::kStretch && options.hierarchy_min_faces > 0 &&
                            problem.F.rows() >= options.hierarchy_min_faces;
  // Progress: one share per descent. The hierarchy's levels are planned from the vertex count (a chart
  // that coarsens less skips the shares of the levels it lacks, so the fraction never goes back).
  int planned_levels = 0;
  if (hierarchical)  // ratio > 1 and coarsest_vertices >= 3 (checked above), so n falls each time
    for (double n = nv; std::ceil(n / options.hierarchy.ratio) >= options.hierarchy.coarsest_vertices &&
                        std::ceil(n / options.hierarchy.ratio) < n;
         n = std::ceil(n / options.hierarchy.ratio))
      ++planned_levels;
  int const stages = 1 + signal_levels + planned_levels;
  int stage = 0;
  // Minimizes the objective of `p` (a level of the chart or the chart) from x, which is replaced by
  // the result when that is a valid embedding. Only a cancel is an error: a failed descent keeps x.
  auto descend = [&](ChartProblem const& p, std::vector<int> const& bnd, MatrixX2d& x,
                     EnergyOptions const& eo, ParamMetric m, int max_iterations) -> Status {
    DescentOptions d = options.descent;
    d.max_iterations = max_iterations;
    ChartObjective objective = [&](MatrixX2d const& y, MatrixX2d* g) {
      return chartEnergy(p, y, m, eo, g);
    };
    ChartHessian hess;
    if (options.use_hessian)
      hess = [&](MatrixX2d const& y, Eigen::SparseMatrix<double>* H) {
        return chartHessianProxy(p, y, m, eo, H);
      };
    MatrixX2d y = x;
    auto r = minimizeInjective(p.F, p.V, bnd, objective, hess, y, d, progress, "param",
                               result.iterations, static_cast<double>(stage) / stages);
    ++stage;
    if (!r) {
      if (r.status().code() == StatusCode::kCancelled) return r.status();
      return Status::ok();
    }
    result.iterations += r->iterations;
    if (checkEmbedding(p.F, y, bnd).valid) x = std::move(y);
    return Status::ok();
  };
  auto runStage = [&](EnergyOptions const& eo, ParamMetric m, int max_iterations) -> Status {
    Status s = descend(problem, boundary, uv, eo, m, max_iterations);
    if (s) last_valid = uv;
    return s;
  };
  // The λ continuation: levels λ·f^k, k = signal_levels-1 … 0, from x.
  auto continuation = [&](ChartProblem const& p, std::vector<int> const& bnd, MatrixX2d& x,
                          EnergyOptions const& eo) -> Status {
    for (int level = signal_levels - 1; level >= 0; --level) {
      EnergyOptions lo = eo;
      lo.stretch_fraction = lambda * std::pow(options.level_factor, level);
      // Intermediate levels only need to bring the chart near the next level's basin.
      int const budget = level == 0 ? options.signal_iterations
                                    : std::max(1, options.signal_iterations / 4);
      if (Status s = descend(p, bnd, x, lo, metric, budget); !s) return s;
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
    ChartHierarchy hierarchy;
    if (hierarchical && !flat_signal) {
      double const at = static_cast<double>(stage) / stages;
      auto built = buildChartHierarchy(problem.F, uv, options.hierarchy, [&] {
        return !progress || progress(Progress{"param", at, result.iterations, 0, {}, 0});
      });
      if (!built) return built.status();
      hierarchy = std::move(*built);
    }
    std::vector<ChartLevel> const& levels = hierarchy.levels;
    // The coarse levels' problems, boundaries and starts (the UVs the hierarchy is built at). A
    // level that is not a disk or not an embedding there (none was seen; the build is meant to rule
    // both out) sends the chart to the flat continuation instead.
    int const top = static_cast<int>(levels.size()) - 1;
    std::vector<ChartProblem> coarse(levels.size());
    std::vector<std::vector<int>> bnd(levels.size());
    std::vector<MatrixX2d> start(levels.size());
    for (int k = 0; k <= top; ++k) start[k] = levelUv(uv, levels[k]);
    bool usable = top >= 1;
    for (int k = 1; k <= top && usable; ++k) {
      // A cancel is heard between the levels' O(#F) steps too (restriction, prolongation).
      if (progress && !progress(Progress{"param", static_cast<double>(stage) / stages,
                                         result.iterations, 0, {}, 0}))
        return cancelled("parameterization cancelled");
      coarse[k] = restrictProblem(problem, uv, levels[k]);
      auto b = checkDiskTopology(coarse[k].F, static_cast<int>(coarse[k].V.rows()));
      usable = b.isOk() && checkEmbedding(coarse[k].F, start[k], *b).valid;
      if (usable) bnd[k] = std::move(*b);
    }
    if (usable) {
      // Coarse to fine (paper §5): the λ continuation on the coarsest level, then each finer level
      // at λ from the coarser one's solution, the chart itself last.
      stage = std::max(stage, stages - signal_levels - top);
      bnd[0] = boundary;
      MatrixX2d x;
      for (int k = top; k >= 0; --k) {
        ChartProblem const& p = k > 0 ? coarse[k] : problem;
        EnergyOptions const level_eo =
            k > 0 ? normalizedEnergyOptions(p, start[k], metric, lambda) : eo;
        if (k == top) {
          x = start[k];
        } else {
          if (progress && !progress(Progress{"param", static_cast<double>(stage) / stages,
                                             result.iterations, 0, {}, 0}))
            return cancelled("parameterization cancelled");
          // The coarser solution, prolonged (by default the level's start; hierarchy_step).
          MatrixX2d const target = prolongate(hierarchy, k + 1, x);
          MatrixX2d begin = start[k] + options.hierarchy_step * (target - start[k]);
          relaxHotSpots(p, bnd[k], begin, metric, level_eo);
          x = injectiveBlend(p.F, bnd[k], start[k], begin);
        }
        Status s = k == top ? continuation(p, bnd[k], x, level_eo)
                            : descend(p, bnd[k], x, level_eo, metric, options.signal_iterations);
        if (!s) return s;
      }
      if (checkEmbedding(problem.F, x, boundary).valid) {
        uv = std::move(x);
        last_valid = uv;
      }
    } else if (!flat_signal) {
      stage = std::max(stage, stages - signal_levels);
      if (Status s = continuation(problem, boundary, uv, eo); !s) return s;
      last_valid = uv;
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
