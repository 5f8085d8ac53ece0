// Variational shape approximation with a signal term; see segment.h. Source paper: Cohen-Steiner,
// Alliez, Desbrun, "Variational Shape Approximation", SIGGRAPH 2004.
#include "sigparam/charts/segment.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "sigparam/mesh/topology.h"
#include "sigparam/util/quaternary_heap.h"

namespace sigparam {
namespace {

using Feature = Eigen::VectorXd;

struct Proxy {
  Feature mean;  // normalized-normal part renormalized
  int seed = 0;
};

double cost(Feature const& f, Feature const& p, double area) { return area * (f - p).squaredNorm(); }

// A graph over faces (or clusters of faces): the neighbours of node i are nbr[offset[i] ..
// offset[i+1]), in a fixed order.
struct Graph {
  std::vector<int> offset, nbr;
  int size() const { return static_cast<int>(offset.size()) - 1; }
};

// The face graph across edges: face f's neighbours in corner order (adj.neighbour[f][0..2]).
Graph faceGraph(FaceAdjacency const& adj) {
  Graph g;
  g.offset.reserve(adj.neighbour.size() + 1);
  g.offset.push_back(0);
  for (auto const& n : adj.neighbour) {
    for (int k = 0; k < 3; ++k)
      if (n[k] >= 0) g.nbr.push_back(n[k]);
    g.offset.push_back(static_cast<int>(g.nbr.size()));
  }
  return g;
}

// The nodes' features and areas in one block, a row per node (the flood reads a node's row for
// every item it pushes: one cache line instead of a vector's pointer, its storage and the area).
// Rows start aligned as a Feature's own storage is (EIGEN_MAX_ALIGN_BYTES), so that a cost (Eigen's
// vectorized sum) adds in the same order and gives the same bits as cost() on the Features.
class FeatureRows {
  static constexpr int kAlign = EIGEN_MAX_ALIGN_BYTES > 8 ? EIGEN_MAX_ALIGN_BYTES / 8 : 1;  // doubles

 public:
  FeatureRows(std::vector<Feature> const& feat, std::vector<double> const& area)
      : dim_(feat.empty() ? 0 : static_cast<int>(feat[0].size())), stride_((dim_ + kAlign) / kAlign * kAlign) {
    data_.assign(feat.size() * static_cast<size_t>(stride_), 0.0);
    for (size_t i = 0; i < feat.size(); ++i) {
      std::copy(feat[i].data(), feat[i].data() + dim_, &data_[i * stride_]);
      data_[i * stride_ + dim_] = area[i];
    }
  }
  int size() const { return static_cast<int>(data_.size() / stride_); }
  Eigen::Map<Feature const, Eigen::AlignedMax> feature(int i) const {
    return Eigen::Map<Feature const, Eigen::AlignedMax>(&data_[static_cast<size_t>(i) * stride_], dim_);
  }
  double area(int i) const { return data_[static_cast<size_t>(i) * stride_ + dim_]; }

 private:
  int dim_, stride_;
  std::vector<double, Eigen::aligned_allocator<double>> data_;
};

// Partition by priority flooding from each proxy's seed node (VSA "geometry partitioning").
std::vector<int> flood(Graph const& graph, FeatureRows const& rows, std::vector<Proxy> const& proxies,
                       std::vector<int> const& component, std::vector<int> const& fixed_label) {
  int const nf = rows.size();
  struct Item {
    double c;
    int face, proxy;
    bool operator>(Item const& o) const {
      return c != o.c ? c > o.c : (face != o.face ? face > o.face : proxy > o.proxy);
    }
  };
  QuaternaryHeap<Item> pq;
  pq.reserve(static_cast<size_t>(nf) + 64);
  // Per node its label (-1: none yet) and the proxy whose item it was pushed with last: a node's
  // item for a proxy is the same whichever neighbour pushes it (its cost depends on the node and the
  // proxy only), so a second one is a copy that would pop right after the first and be skipped.
  // Items are ordered totally (cost, node, proxy), so leaving the copies out pops the same sequence.
  struct State {
    int label = -1, pushed = -1;
  };
  std::vector<State> state(static_cast<size_t>(nf));
  auto grow = [&](int from, int p) {
    for (int e = graph.offset[from]; e < graph.offset[from + 1]; ++e) {
      int const g = graph.nbr[e];
      State& sg = state[static_cast<size_t>(g)];
      if (sg.label >= 0 || sg.pushed == p) continue;
      sg.pushed = p;
      pq.push({rows.area(g) * (rows.feature(g) - proxies[p].mean).squaredNorm(), g, p});  // cost()
    }
  };
  for (int p = 0; p < static_cast<int>(proxies.size()); ++p) {
    int s = proxies[p].seed;
    if (state[static_cast<size_t>(s)].label >= 0) continue;
    state[static_cast<size_t>(s)].label = p;
    grow(s, p);
  }
  while (!pq.empty()) {
    Item const it = pq.popMin();
    State& si = state[static_cast<size_t>(it.face)];
    if (si.label >= 0) continue;
    si.label = it.proxy;
    grow(it.face, it.proxy);
  }
  // Nodes not reached (components without a seed) keep a label per component.
  std::vector<int> label(static_cast<size_t>(nf));
  for (int f = 0; f < nf; ++f) {
    int const l = state[static_cast<size_t>(f)].label;
    label[static_cast<size_t>(f)] = l >= 0 ? l : fixed_label[component[f]];
  }
  return label;
}

// Lloyd iterations of VSA on `graph` (lloyd_iterations of flood, proxy fitting and re-seeding at
// each region's best-fitting node, then a last flood); proxies are updated, the labels returned.
// False when tick asked to stop.
bool lloyd(Graph const& graph, std::vector<Feature> const& feat, FeatureRows const& rows,
           std::vector<double> const& area, std::vector<int> const& component, std::vector<int> const& comp_label,
           int nc, int iterations, std::vector<Proxy>& proxies, std::vector<int>& label, ProgressTicker& tick) {
  int const n = graph.size();
  for (int it = 0; it < iterations; ++it) {
    label = flood(graph, rows, proxies, component, comp_label);
    if (!tick(0)) return false;
    // Proxy fitting.
    std::vector<Feature> sum(proxies.size(), Feature::Zero(3 + nc));
    for (int f = 0; f < n; ++f) sum[label[f]] += area[f] * feat[f];
    for (size_t p = 0; p < proxies.size(); ++p) {
      Feature m = sum[p];
      double nn = m.head<3>().norm();
      if (nn > 0) m.head<3>() /= nn;
      proxies[p].mean = m;
    }
    // Normalize the signal part by region area.
    std::vector<double> region_area(proxies.size(), 0);
    for (int f = 0; f < n; ++f) region_area[label[f]] += area[f];
    for (size_t p = 0; p < proxies.size(); ++p) {
      if (nc > 0 && region_area[p] > 0) proxies[p].mean.tail(nc) = sum[p].tail(nc) / region_area[p];
    }
    // New seeds: the best-fitting node of each region.
    std::vector<double> best(proxies.size(), INFINITY);
    for (int f = 0; f < n; ++f) {
      double c = cost(feat[f], proxies[label[f]].mean, 1.0);
      if (c < best[label[f]]) {
        best[label[f]] = c;
        proxies[label[f]].seed = f;
      }
    }
  }
  label = flood(graph, rows, proxies, component, comp_label);
  return tick(0);
}

// Cuts elongated charts at the median of their main principal axis (area-weighted face centroids)
// until every chart's ratio of principal standard deviations is at most max_elongation.
std::vector<int> splitElongated(Mesh const& mesh, std::vector<int> const& weld, FaceAdjacency const& adj,
                                ChartSet const& charts, std::vector<double> const& area,
                                SegmentOptions const& o, ProgressTicker& tick) {
  std::vector<int> fc = charts.face_chart;
  int next_id = charts.count;
  std::vector<std::vector<int>> work = chartFaceLists(charts);
  int guard = 0;
  size_t done_faces = 0;
  size_t const nf = static_cast<size_t>(mesh.numFaces());
  while (!work.empty() && guard++ < 100000) {
    if (!tick(nf > 0 ? double(done_faces) / double(nf) : 1.0, "splitting elongated charts")) break;
    std::vector<int> faces = std::move(work.back());
    work.pop_back();
    if (faces.size() < 4) {
      done_faces += faces.size();
      continue;
    }
    std::vector<Eigen::Vector3d> c(faces.size());
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    double wsum = 0;
    for (size_t i = 0; i < faces.size(); ++i) {
      int f = faces[i];
      c[i] = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))).transpose() / 3;
      mean += area[f] * c[i];
      wsum += area[f];
    }
    if (!(wsum > 0)) {
      done_faces += faces.size();
      continue;
    }
    mean /= wsum;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < faces.size(); ++i) cov += area[faces[i]] * (c[i] - mean) * (c[i] - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov / wsum);
    double const l1 = std::max(0.0, es.eigenvalues()(2)), l2 = std::max(0.0, es.eigenvalues()(1));
    if (l1 <= o.max_elongation * o.max_elongation * l2) {
      done_faces += faces.size();
      continue;
    }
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
                             std::vector<int> fc, ProgressTicker* tick = nullptr) {
  ChartSet cur = compactCharts(std::move(fc));
  std::vector<std::vector<int>> lists = chartFaceLists(cur);
  fc = cur.face_chart;
  for (int pass = 0; pass < 8; ++pass) {
    bool changed = false;
    for (int f = 0; f < mesh.numFaces(); ++f) {
      if (tick && (f & 1023) == 0 &&
          !(*tick)((pass + double(f) / mesh.numFaces()) / 8, "filling notches")) {
        return fc;
      }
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

namespace {

// Above this many faces VSA runs on clusters of faces (at most this many), then refines the regions
// at full resolution: a Lloyd iteration costs a flood of the whole graph, and VSA runs about
// (max_charts + 1) · (lloyd_iterations + 1) of them. Meshes with fewer faces are segmented face by
// face. 16384 keeps every bundled model on the direct path.
constexpr int kMaxVsaNodes = 16384;
// Lloyd iterations at full resolution after a clustered VSA.
constexpr int kRefineIterations = 2;

// Clusters of about ceil(#F / max_nodes) faces: grown breadth-first across edges from the lowest
// unassigned face, taking only faces whose normal is within 30° of the seed's (so that no cluster
// straddles a crease VSA should follow). Deterministic. Returns the node of every face and the
// number of nodes.
std::vector<int> clusterFaces(Graph const& faces, std::vector<Eigen::Vector3d> const& normal,
                              int max_nodes, int* count) {
  int const nf = faces.size();
  int const target = (nf + max_nodes - 1) / max_nodes;
  double const cos_limit = std::cos(30 * M_PI / 180);
  std::vector<int> node(nf, -1);
  std::vector<int> queue;
  int next = 0;
  for (int f = 0; f < nf; ++f) {
    if (node[f] >= 0) continue;
    int const id = next++;
    node[f] = id;
    int size = 1;
    queue.assign(1, f);
    for (size_t q = 0; q < queue.size() && size < target; ++q) {
      int const g = queue[q];
      for (int e = faces.offset[g]; e < faces.offset[g + 1] && size < target; ++e) {
        int const h = faces.nbr[e];
        if (node[h] >= 0 || normal[h].dot(normal[f]) < cos_limit) continue;
        node[h] = id;
        ++size;
        queue.push_back(h);
      }
    }
  }
  *count = next;
  return node;
}

}  // namespace

Result<ChartSet> segmentCharts(Mesh const& mesh, Signal const* signal, SegmentOptions const& o,
                               ProgressCallback const& progress) {
  int const nf = mesh.numFaces();
  ChartSet result;
  if (nf == 0) return result;
  ProgressTicker tick(progress, "charts");
  auto stopped = [] { return cancelled("charts: cancelled"); };
  if (!tick(0, "adjacency")) return stopped();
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
    if (!tick(0.02, "sampling the signal")) return stopped();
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
  Graph const face_graph = faceGraph(adj);

  // The graph VSA runs on: the faces, or (large meshes) clusters of faces with their area-weighted
  // features, as proxies average them.
  bool const clustered = nf > kMaxVsaNodes;
  int nodes = nf;
  std::vector<int> node_of(nf);
  Graph cluster_graph;
  std::vector<Feature> node_feat;
  std::vector<double> node_area;
  std::vector<int> node_component;
  if (clustered) {
    if (!tick(0.04, "clustering faces")) return stopped();
    node_of = clusterFaces(face_graph, normal, kMaxVsaNodes, &nodes);
    node_feat.assign(nodes, Feature::Zero(3 + nc));
    node_area.assign(nodes, 0.0);
    node_component.assign(nodes, 0);
    for (int f = 0; f < nf; ++f) {
      node_feat[node_of[f]] += area[f] * feat[f];
      node_area[node_of[f]] += area[f];
      node_component[node_of[f]] = component[f];
    }
    for (int v = 0; v < nodes; ++v) {
      double const nn = node_feat[v].head<3>().norm();
      if (nn > 0) node_feat[v].head<3>() /= nn;
      if (nc > 0 && node_area[v] > 0) node_feat[v].tail(nc) /= node_area[v];
    }
    // Node adjacency: each neighbouring node once, in the order first met over the faces.
    std::vector<std::vector<int>> nb(nodes);
    for (int f = 0; f < nf; ++f) {
      for (int e = face_graph.offset[f]; e < face_graph.offset[f + 1]; ++e) {
        int const a = node_of[f], b = node_of[face_graph.nbr[e]];
        if (a != b && std::find(nb[a].begin(), nb[a].end(), b) == nb[a].end()) nb[a].push_back(b);
      }
    }
    cluster_graph.offset.assign(1, 0);
    for (auto const& list : nb) {
      cluster_graph.nbr.insert(cluster_graph.nbr.end(), list.begin(), list.end());
      cluster_graph.offset.push_back(static_cast<int>(cluster_graph.nbr.size()));
    }
  } else {
    for (int f = 0; f < nf; ++f) node_of[f] = f;
  }
  Graph const& graph = clustered ? cluster_graph : face_graph;
  std::vector<Feature> const& gfeat = clustered ? node_feat : feat;
  std::vector<double> const& garea = clustered ? node_area : area;
  std::vector<int> const& gcomp = clustered ? node_component : component;
  FeatureRows const grows(gfeat, garea);

  // One proxy per component to start, seeded at the component's first face.
  std::vector<Proxy> proxies;
  std::vector<int> comp_label(ncomp);
  for (int f = 0, next = 0; f < nf && next < ncomp; ++f) {
    if (component[f] == next) {
      comp_label[next] = static_cast<int>(proxies.size());
      proxies.push_back({feat[f], node_of[f]});
      ++next;
    }
  }
  std::vector<int> label;  // per node
  // VSA takes 0.05–0.85 of the stage, advancing with the proxies inserted.
  {
    ProgressTicker t = tick.part(0.05, 0.85);
    if (!lloyd(graph, gfeat, grows, garea, gcomp, comp_label, nc, o.lloyd_iterations, proxies, label, t)) {
      return stopped();
    }
  }
  std::vector<char> is_seed(nodes, 0);
  while (static_cast<int>(proxies.size()) < o.max_charts) {
    // Worst face by normal deviation from its proxy (at full resolution also when clustered).
    int worst = -1;
    double worst_cos = 2;
    std::fill(is_seed.begin(), is_seed.end(), 0);
    for (Proxy const& p : proxies) is_seed[p.seed] = 1;
    for (int f = 0; f < nf; ++f) {
      if (area[f] <= 0 || is_seed[node_of[f]]) continue;
      double c = normal[f].dot(proxies[label[node_of[f]]].mean.head<3>());
      if (c < worst_cos) {
        worst_cos = c;
        worst = f;
      }
    }
    if (worst < 0 || worst_cos >= cos_max) break;
    proxies.push_back({feat[worst], node_of[worst]});
    double const done = static_cast<double>(proxies.size()) / o.max_charts;
    ProgressTicker t = tick.part(0.05 + 0.8 * done, 0.05 + 0.8 * done);
    if (!lloyd(graph, gfeat, grows, garea, gcomp, comp_label, nc, o.lloyd_iterations, proxies, label, t) ||
        !tick(0.05 + 0.8 * done, std::to_string(proxies.size()) + " charts")) {
      return stopped();
    }
  }
  if (clustered) {
    // Back to faces: each region re-seeded at its best-fitting face, then Lloyd at full resolution.
    std::vector<double> best(proxies.size(), INFINITY);
    for (int f = 0; f < nf; ++f) {
      int const p = label[node_of[f]];
      double const c = cost(feat[f], proxies[p].mean, 1.0);
      if (c < best[p]) {
        best[p] = c;
        proxies[p].seed = f;
      }
    }
    ProgressTicker t = tick.part(0.85, 0.88);
    if (!lloyd(face_graph, feat, FeatureRows(feat, area), area, component, comp_label, nc, kRefineIterations, proxies, label, t)) {
      return stopped();
    }
  }
  if (!tick(0.88, "making disks")) return stopped();
  ChartSet disks = makeDisks(mesh, compactCharts(label));

  // Merge tiny charts into the neighbour sharing the most edges, if the union is a disk.
  std::vector<int> fc = disks.face_chart;
  for (int pass = 0; pass < 3; ++pass) {
    if (!tick(0.89, "merging small charts")) return stopped();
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
  if (!tick(0.9, "merging small charts")) return stopped();
  if (o.max_elongation > 0) {
    ProgressTicker t = tick.part(0.9, 0.95);
    fc = splitElongated(mesh, weld, adj, compactCharts(fc), area, o, t);
    if (t.cancelled()) return stopped();
  }
  if (o.fill_notches) {
    ProgressTicker t = tick.part(0.95, 1);
    fc = fillNotches(mesh, weld, adj, std::move(fc), &t);
    if (t.cancelled()) return stopped();
  }
  return compactCharts(fc);
}

}  // namespace sigparam
