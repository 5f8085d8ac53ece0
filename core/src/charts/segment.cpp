// Variational shape approximation with a signal term; see segment.h. Source paper: Cohen-Steiner,
// Alliez, Desbrun, "Variational Shape Approximation", SIGGRAPH 2004.
#include "sigparam/charts/segment.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <queue>

#include "sigparam/mesh/topology.h"

namespace sigparam {
namespace {

using Feature = Eigen::VectorXd;

struct Proxy {
  Feature mean;  // normalized-normal part renormalized
  int seed = 0;
};

double cost(Feature const& f, Feature const& p, double area) { return area * (f - p).squaredNorm(); }

// Partition by priority flooding from each proxy's seed face (VSA "geometry partitioning").
std::vector<int> flood(FaceAdjacency const& adj, std::vector<Feature> const& feat,
                       std::vector<double> const& area, std::vector<Proxy> const& proxies,
                       std::vector<int> const& component, std::vector<int> const& fixed_label) {
  int const nf = static_cast<int>(feat.size());
  std::vector<int> label(nf, -1);
  struct Item {
    double c;
    int face, proxy;
    bool operator>(Item const& o) const {
      return c != o.c ? c > o.c : (face != o.face ? face > o.face : proxy > o.proxy);
    }
  };
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
  for (int p = 0; p < static_cast<int>(proxies.size()); ++p) {
    int s = proxies[p].seed;
    if (label[s] >= 0) continue;
    label[s] = p;
    for (int k = 0; k < 3; ++k) {
      int g = adj.neighbour[s][k];
      if (g >= 0 && label[g] < 0) pq.push({cost(feat[g], proxies[p].mean, area[g]), g, p});
    }
  }
  while (!pq.empty()) {
    Item it = pq.top();
    pq.pop();
    if (label[it.face] >= 0) continue;
    label[it.face] = it.proxy;
    for (int k = 0; k < 3; ++k) {
      int g = adj.neighbour[it.face][k];
      if (g >= 0 && label[g] < 0) {
        pq.push({cost(feat[g], proxies[it.proxy].mean, area[g]), g, it.proxy});
      }
    }
  }
  // Faces not reached (components without a seed) keep a label per component.
  for (int f = 0; f < nf; ++f) {
    if (label[f] < 0) label[f] = fixed_label[component[f]];
  }
  return label;
}

// Cuts elongated charts at the median of their main principal axis (area-weighted face centroids)
// until every chart's ratio of principal standard deviations is at most max_elongation.
std::vector<int> splitElongated(Mesh const& mesh, std::vector<int> const& weld, FaceAdjacency const& adj,
                                ChartSet const& charts, std::vector<double> const& area,
                                SegmentOptions const& o) {
  std::vector<int> fc = charts.face_chart;
  int next_id = charts.count;
  std::vector<std::vector<int>> work = chartFaceLists(charts);
  int guard = 0;
  while (!work.empty() && guard++ < 100000) {
    std::vector<int> faces = std::move(work.back());
    work.pop_back();
    if (faces.size() < 4) continue;
    std::vector<Eigen::Vector3d> c(faces.size());
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    double wsum = 0;
    for (size_t i = 0; i < faces.size(); ++i) {
      int f = faces[i];
      c[i] = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))).transpose() / 3;
      mean += area[f] * c[i];
      wsum += area[f];
    }
    if (!(wsum > 0)) continue;
    mean /= wsum;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < faces.size(); ++i) cov += area[faces[i]] * (c[i] - mean) * (c[i] - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov / wsum);
    double const l1 = std::max(0.0, es.eigenvalues()(2)), l2 = std::max(0.0, es.eigenvalues()(1));
    if (l1 <= o.max_elongation * o.max_elongation * l2) continue;
    Eigen::Vector3d axis = es.eigenvectors().col(2);
    std::vector<std::pair<double, int>> proj(faces.size());
    for (size_t i = 0; i < faces.size(); ++i) proj[i] = {axis.dot(c[i] - mean), faces[i]};
    std::sort(proj.begin(), proj.end());
    std::vector<int> a, b;
    for (size_t i = 0; i < proj.size(); ++i) (i < proj.size() / 2 ? a : b).push_back(proj[i].second);
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    for (int f : b) fc[f] = next_id;
    ++next_id;
    // The halves may not be connected disks: split them further into disks.
    for (std::vector<int>* part : {&a, &b}) {
      std::vector<std::vector<int>> pieces = splitIntoDisks(mesh, weld, adj, *part);
      for (size_t k = 0; k < pieces.size(); ++k) {
        std::sort(pieces[k].begin(), pieces[k].end());
        if (k > 0) {
          for (int f : pieces[k]) fc[f] = next_id;
          ++next_id;
        }
        work.push_back(std::move(pieces[k]));
      }
    }
  }
  return fc;
}

}  // namespace

// Moves every face that has two or three edge neighbours in one other chart into that chart (when
// both charts stay disks), until nothing moves. Such a face is a one-face notch in the other chart's
// border: its two sides are far apart on the surface but, with a free boundary, the parameterization
// can close the notch to less than a texel, so bilinear reconstruction there mixes texels of
// distant surface points. Median cuts (splitElongated) and Voronoi borders leave many of them.
namespace {

std::vector<int> fillNotches(Mesh const& mesh, std::vector<int> const& weld, FaceAdjacency const& adj,
                             std::vector<int> fc) {
  ChartSet cur = compactCharts(std::move(fc));
  std::vector<std::vector<int>> lists = chartFaceLists(cur);
  fc = cur.face_chart;
  for (int pass = 0; pass < 8; ++pass) {
    bool changed = false;
    for (int f = 0; f < mesh.numFaces(); ++f) {
      int const c = fc[f];
      int d = -1;
      for (int k = 0; k < 3 && d < 0; ++k) {
        int const g = adj.neighbour[f][k];
        if (g < 0 || fc[g] == c) continue;
        for (int l = k + 1; l < 3; ++l) {
          int const h = adj.neighbour[f][l];
          if (h >= 0 && fc[h] == fc[g]) d = fc[g];
        }
      }
      if (d < 0) continue;
      std::vector<int> rest;
      rest.reserve(lists[c].size());
      for (int x : lists[c]) {
        if (x != f) rest.push_back(x);
      }
      std::vector<int> grown = lists[d];
      grown.insert(std::upper_bound(grown.begin(), grown.end(), f), f);
      if (!diskTopology(extractChart(mesh, weld, grown)).isDisk()) continue;
      if (!rest.empty() && !diskTopology(extractChart(mesh, weld, rest)).isDisk()) continue;
      lists[c] = std::move(rest);
      lists[d] = std::move(grown);
      fc[f] = d;
      changed = true;
    }
    if (!changed) break;
  }
  return fc;
}

}  // namespace

ChartSet fillChartNotches(Mesh const& mesh, ChartSet const& charts) {
  if (static_cast<int>(charts.face_chart.size()) != mesh.numFaces()) return charts;  // caller bug
  std::vector<int> const weld = weldByPosition(mesh);
  FaceAdjacency const adj = faceAdjacency(mesh, weld);
  return compactCharts(fillNotches(mesh, weld, adj, charts.face_chart));
}

ChartSet segmentCharts(Mesh const& mesh, Signal const* signal, SegmentOptions const& o,
                       ProgressCallback const& progress) {
  int const nf = mesh.numFaces();
  ChartSet result;
  if (nf == 0) return result;
  std::vector<int> const weld = weldByPosition(mesh);
  FaceAdjacency const adj = faceAdjacency(mesh, weld);
  int ncomp = 0;
  std::vector<int> const component = faceComponents(adj, &ncomp);

  // Features: unit normal (+ weighted normalized signal).
  int const nc = signal ? signal->channels() : 0;
  std::vector<Feature> feat(nf, Feature::Zero(3 + nc));
  std::vector<Eigen::Vector3d> normal(nf);
  std::vector<double> area(nf);
  for (int f = 0; f < nf; ++f) {
    Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)).transpose();
    Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1)).transpose();
    Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2)).transpose();
    Eigen::Vector3d n = (b - a).cross(c - a);
    area[f] = 0.5 * n.norm();
    normal[f] = area[f] > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
    feat[f].head<3>() = normal[f];
  }
  if (signal && o.signal_weight > 0) {
    std::vector<SurfacePoint> pts(nf);
    for (int f = 0; f < nf; ++f) pts[f].face = f;
    Eigen::MatrixXd values;
    signal->evaluateMany(pts, values);
    SignalEncoding enc = signal->encoding();
    for (int f = 0; f < nf; ++f) {
      for (int c = 0; c < nc; ++c) {
        double range = (c < static_cast<int>(enc.hi.size())) ? enc.hi[c] - enc.lo[c] : 1.0;
        if (range == 0) range = 1;
        feat[f](3 + c) = o.signal_weight * values(f, c) / range;
      }
    }
  }
  double const cos_max = std::cos(o.max_normal_angle_deg * M_PI / 180.0);

  // One proxy per component to start, seeded at the component's first face.
  std::vector<Proxy> proxies;
  std::vector<int> comp_label(ncomp);
  for (int f = 0, next = 0; f < nf && next < ncomp; ++f) {
    if (component[f] == next) {
      comp_label[next] = static_cast<int>(proxies.size());
      proxies.push_back({feat[f], f});
      ++next;
    }
  }
  std::vector<int> label;
  auto fit = [&]() {
    for (int it = 0; it < o.lloyd_iterations; ++it) {
      label = flood(adj, feat, area, proxies, component, comp_label);
      // Proxy fitting.
      std::vector<Feature> sum(proxies.size(), Feature::Zero(3 + nc));
      for (int f = 0; f < nf; ++f) sum[label[f]] += area[f] * feat[f];
      for (size_t p = 0; p < proxies.size(); ++p) {
        Feature m = sum[p];
        double nn = m.head<3>().norm();
        if (nn > 0) m.head<3>() /= nn;
        proxies[p].mean = m;
      }
      // Normalize the signal part by region area.
      std::vector<double> region_area(proxies.size(), 0);
      for (int f = 0; f < nf; ++f) region_area[label[f]] += area[f];
      for (size_t p = 0; p < proxies.size(); ++p) {
        if (nc > 0 && region_area[p] > 0) proxies[p].mean.tail(nc) = sum[p].tail(nc) / region_area[p];
      }
      // New seeds: the best-fitting face of each region.
      std::vector<double> best(proxies.size(), INFINITY);
      for (int f = 0; f < nf; ++f) {
        double c = cost(feat[f], proxies[label[f]].mean, 1.0);
        if (c < best[label[f]]) {
          best[label[f]] = c;
          proxies[label[f]].seed = f;
        }
      }
    }
    label = flood(adj, feat, area, proxies, component, comp_label);
  };
  fit();
  while (static_cast<int>(proxies.size()) < o.max_charts) {
    // Worst face by normal deviation from its proxy.
    int worst = -1;
    double worst_cos = 2;
    std::vector<char> is_seed(nf, 0);
    for (Proxy const& p : proxies) is_seed[p.seed] = 1;
    for (int f = 0; f < nf; ++f) {
      if (area[f] <= 0 || is_seed[f]) continue;
      double c = normal[f].dot(proxies[label[f]].mean.head<3>());
      if (c < worst_cos) {
        worst_cos = c;
        worst = f;
      }
    }
    if (worst < 0 || worst_cos >= cos_max) break;
    proxies.push_back({feat[worst], worst});
    fit();
    if (!report(progress, {"charts", static_cast<double>(proxies.size()) / o.max_charts, 0, 0,
                           std::to_string(proxies.size()) + " charts"})) {
      break;
    }
  }
  ChartSet disks = makeDisks(mesh, compactCharts(label));

  // Merge tiny charts into the neighbour sharing the most edges, if the union is a disk.
  std::vector<int> fc = disks.face_chart;
  for (int pass = 0; pass < 3; ++pass) {
    ChartSet cur = compactCharts(fc);
    std::vector<std::vector<int>> lists = chartFaceLists(cur);
    bool changed = false;
    for (int c = 0; c < cur.count; ++c) {
      if (static_cast<int>(lists[c].size()) >= o.min_chart_faces || lists[c].empty()) continue;
      std::vector<std::pair<int, int>> shared;  // (count, chart)
      for (int f : lists[c]) {
        for (int k = 0; k < 3; ++k) {
          int g = adj.neighbour[f][k];
          if (g < 0 || cur.face_chart[g] == c) continue;
          int d = cur.face_chart[g];
          auto it = std::find_if(shared.begin(), shared.end(), [&](auto const& s) { return s.second == d; });
          if (it == shared.end()) shared.push_back({1, d}); else ++it->first;
        }
      }
      std::sort(shared.begin(), shared.end(), [](auto const& a, auto const& b) {
        return a.first != b.first ? a.first > b.first : a.second < b.second;
      });
      for (auto const& [count, d] : shared) {
        if (lists[d].empty()) continue;
        std::vector<int> uni = lists[d];
        uni.insert(uni.end(), lists[c].begin(), lists[c].end());
        std::sort(uni.begin(), uni.end());
        if (diskTopology(extractChart(mesh, weld, uni)).isDisk()) {
          for (int f : lists[c]) cur.face_chart[f] = d;
          lists[d] = std::move(uni);
          lists[c].clear();
          changed = true;
          break;
        }
      }
    }
    fc = cur.face_chart;
    if (!changed) break;
  }
  if (o.max_elongation > 0) fc = splitElongated(mesh, weld, adj, compactCharts(fc), area, o);
  if (o.fill_notches) fc = fillNotches(mesh, weld, adj, std::move(fc));
  return compactCharts(fc);
}

}  // namespace sigparam
