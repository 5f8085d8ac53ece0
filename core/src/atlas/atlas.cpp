#include "sigparam/atlas/atlas.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "sigparam/atlas/pack.h"
#include "sigparam/mesh/topology.h"
#include "sigparam/param/parameterize_chart.h"
#include "sigparam/util/parallel.h"

namespace sigparam {
namespace {

ParamMetric toParamMetric(Metric m) {
  switch (m) {
    case Metric::kLinear: return ParamMetric::kLinear;
    case Metric::kConstant: return ParamMetric::kConstant;
    case Metric::kStretch: return ParamMetric::kStretch;
  }
  return ParamMetric::kLinear;
}

}  // namespace

void allocateChartAreas(ParameterizedCharts& pcs, FaceTensors const& tensors, Metric metric, double area_floor) {
  int const n = static_cast<int>(pcs.charts.size());
  double const p = allocationExponent(metric);
  std::vector<double> a3(n, 0.0), k(n, 0.0);
  double sum_a = 0, sum_k = 0;
  for (int c = 0; c < n; ++c) {
    for (int f : pcs.charts[c].faces) a3[c] += tensors.area[f];
    sum_a += a3[c];
    double const e = pcs.charts[c].energy;
    k[c] = (metric == Metric::kStretch || !(e > 0) || !std::isfinite(e)) ? 0.0 : std::pow(e, p);
    sum_k += k[c];
  }
  double const floor = (metric == Metric::kStretch || sum_k <= 0) ? 1.0 : area_floor;
  for (int c = 0; c < n; ++c) {
    double w = floor * (sum_a > 0 ? a3[c] / sum_a : 1.0 / n);
    if (sum_k > 0) w += (1 - floor) * k[c] / sum_k;
    pcs.charts[c].weight = w;
  }
}

Result<ParameterizedCharts> chartsAsLaidOut(Mesh const& mesh, ChartSet const& charts, FaceTensors const& tensors,
                                            Metric metric, double area_floor, bool for_packing) {
  if (!mesh.hasUV()) return invalidArgument("atlas: the mesh has no TEXCOORD_0");
  if (tensors.numFaces() != mesh.numFaces()) return internalError("atlas: tensors do not match the mesh");
  std::vector<std::vector<int>> const lists = chartFaceLists(charts);
  ParameterizedCharts out;
  out.stretch_fraction = 0;
  out.charts.resize(lists.size());
  for (size_t c = 0; c < lists.size(); ++c) {
    ParameterizedChart& pc = out.charts[c];
    pc.faces = lists[c];
    // One chart vertex per mesh vertex of the island: its own UV, whatever other vertices share
    // its position (an island may meet itself at a vertex with two UVs).
    std::unordered_map<int, int> id;
    pc.chart.F.resize(static_cast<Eigen::Index>(pc.faces.size()), 3);
    pc.chart.faces = pc.faces;
    for (size_t i = 0; i < pc.faces.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        int const v = mesh.F(pc.faces[i], k);
        auto [it, inserted] = id.emplace(v, static_cast<int>(pc.chart.vertex_source.size()));
        if (inserted) pc.chart.vertex_source.push_back(v);
        pc.chart.F(static_cast<Eigen::Index>(i), k) = it->second;
      }
    }
    Eigen::Index const nv = static_cast<Eigen::Index>(pc.chart.vertex_source.size());
    pc.chart.V.resize(nv, 3);
    pc.uv.resize(nv, 2);
    for (Eigen::Index v = 0; v < nv; ++v) {
      pc.chart.V.row(v) = mesh.V.row(pc.chart.vertex_source[v]);
      pc.uv.row(v) = mesh.UV.row(pc.chart.vertex_source[v]);
    }
    std::vector<double> face_area(pc.faces.size());
    double area = 0;
    for (size_t i = 0; i < pc.faces.size(); ++i) area += face_area[i] = std::abs(faceUvEdges(mesh, pc.faces[i]).determinant()) / 2;
    if (!(area > 0) || !std::isfinite(area)) {
      if (!for_packing) continue;  // kept as it is: no scale to find (weight 0 below)
      return invalidArgument("atlas: UV island " + std::to_string(c) + " (" + std::to_string(pc.faces.size()) +
                             " faces, first face " + std::to_string(pc.faces.front()) +
                             ") has no UV area to scale");
    }
    // The energy of the faces with UV area: a degenerate UV triangle (an authored layout may have
    // some) has an infinite term, which would void the island's energy (and its signal's claim on
    // texels); one of under 1e-9 of the island's area, a huge one.
    std::vector<int> counted;
    for (size_t i = 0; i < pc.faces.size(); ++i)
      if (face_area[i] > 1e-9 * area) counted.push_back(pc.faces[i]);
    pc.energy = scaleInvariantEnergy(metric, tensors, mesh, counted);
  }
  allocateChartAreas(out, tensors, metric, area_floor);
  return out;
}

Result<ParameterizedCharts> parameterizeCharts(Mesh const& mesh, ChartSet const& charts,
                                               FaceTensors const& tensors,
                                               AtlasBuildOptions const& o,
                                               ProgressCallback const& progress) {
  if (tensors.numFaces() != mesh.numFaces()) {
    return internalError("atlas: tensors do not match the mesh");
  }
  std::vector<int> const weld = weldByPosition(mesh);
  std::vector<std::vector<int>> lists = chartFaceLists(charts);
  ParameterizedCharts out;
  ParamOptions po;
  po.metric = toParamMetric(o.metric);
  po.stretch_fraction = o.stretch_fraction;
  out.stretch_fraction = effectiveStretchFraction(po.metric, o.stretch_fraction);
  int const n = static_cast<int>(lists.size());
  // Charts are independent: optimized in parallel, the largest first (parallelForTicked starts chunks
  // in index order), each result stored in its own slot.
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return lists[a].size() > lists[b].size(); });
  std::vector<double> weight(n);
  for (int i = 0; i < n; ++i) weight[i] = static_cast<double>(lists[order[i]].size());
  out.charts.resize(n);
  std::vector<Status> failure(n);
  auto one = [&](int64_t i, std::function<bool(double)> const& tick) {
    int const c = order[static_cast<size_t>(i)];
    ParameterizedChart& pc = out.charts[c];
    pc.faces = lists[c];
    pc.chart = extractChart(mesh, weld, pc.faces);
    ChartProblem problem;
    problem.F = pc.chart.F;
    problem.V = pc.chart.V;
    for (int f : pc.faces) {
      problem.X.push_back(tensors.X[f]);
      problem.area.push_back(tensors.area[f]);
      problem.htilde.push_back(tensors.htilde[f]);
      problem.imt.push_back(tensors.imt[f]);
    }
    Result<ChartParamResult> r =
        parameterizeChart(problem, po, [&tick](Progress const& p) { return tick(p.fraction); });
    if (!r) {
      failure[c] = Status(r.status().code(), "param: chart " + std::to_string(c) + " (" +
                                                  std::to_string(pc.faces.size()) +
                                                  " faces): " + r.status().message());
      return;
    }
    pc.uv = r->uv;
    pc.energy = r->energy;
    pc.iterations = r->iterations;
  };
  bool const finished = parallelForTicked(n, o.threads, weight, one, [&](double f) {
    return report(progress, {"param", f, 0, 0, std::to_string(n) + " charts"});
  });
  for (int c = 0; c < n; ++c) {  // the first failure in chart order (deterministic)
    if (!failure[c].isOk() && failure[c].code() != StatusCode::kCancelled) return failure[c];
  }
  if (!finished) return cancelled("param: cancelled");
  allocateChartAreas(out, tensors, o.metric, o.area_floor);
  return out;
}

Result<AtlasResult> packAtlas(Mesh const& mesh, ParameterizedCharts const& pcs, int width, int height,
                              int gutter, ProgressCallback const& progress, int threads, bool bilinear_gutter) {
  std::vector<PackChart> in;
  in.reserve(pcs.charts.size());
  for (auto const& pc : pcs.charts) {
    PackChart c;
    c.uv = pc.uv;
    c.F = pc.chart.F;
    c.weight = pc.weight > 0 ? pc.weight : 1e-9;
    in.push_back(std::move(c));
  }
  PackOptions po;
  po.width = width;
  po.height = height;
  po.gutter = gutter;
  po.bilinear_gutter = bilinear_gutter;
  po.threads = threads;
  Result<PackResult> packed = packCharts(in, po, progress);
  if (!packed) return packed.status();

  AtlasResult out;
  out.utilization = packed->utilization;
  for (auto const& pl : packed->placement) out.rotation.push_back(pl.rotation);
  // One result vertex per (chart, input vertex).
  Mesh& r = out.mesh;
  int const nf = mesh.numFaces();
  r.F.resize(nf, 3);
  std::vector<int> source;  // result vertex -> input vertex
  std::vector<Eigen::Vector2d> uv;
  for (size_t c = 0; c < pcs.charts.size(); ++c) {
    auto const& pc = pcs.charts[c];
    std::unordered_map<int, int> id;
    for (size_t i = 0; i < pc.faces.size(); ++i) {
      int const f = pc.faces[i];
      for (int k = 0; k < 3; ++k) {
        int const v = mesh.F(f, k);
        auto [it, inserted] = id.emplace(v, static_cast<int>(source.size()));
        if (inserted) {
          source.push_back(v);
          uv.push_back(packed->uv[c].row(pc.chart.F(static_cast<Eigen::Index>(i), k)).transpose());
        }
        r.F(f, k) = it->second;
      }
    }
  }
  int const nv = static_cast<int>(source.size());
  r.V.resize(nv, 3);
  r.UV.resize(nv, 2);
  for (int v = 0; v < nv; ++v) {
    r.V.row(v) = mesh.V.row(source[v]);
    // Clamp the last ulps of packing arithmetic into [0,1].
    r.UV(v, 0) = std::min(1.0, std::max(0.0, uv[v].x()));
    r.UV(v, 1) = std::min(1.0, std::max(0.0, uv[v].y()));
  }
  for (auto const& [name, values] : mesh.attributes) {
    Eigen::MatrixXd a(nv, values.cols());
    for (int v = 0; v < nv; ++v) a.row(v) = values.row(source[v]);
    r.attributes[name] = std::move(a);
  }
  r.face_primitive = mesh.face_primitive;
  return out;
}

}  // namespace sigparam
