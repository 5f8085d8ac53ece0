#include "sigparam/charts/chart.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <queue>
#include <unordered_map>

#include "sigparam/mesh/topology.h"

namespace sigparam {

std::vector<std::vector<int>> chartFaceLists(ChartSet const& charts) {
  std::vector<std::vector<int>> lists(charts.count);
  for (int f = 0; f < static_cast<int>(charts.face_chart.size()); ++f) {
    lists[charts.face_chart[f]].push_back(f);
  }
  return lists;
}

ChartMesh extractChart(Mesh const& mesh, std::vector<int> const& weld, std::vector<int> const& faces) {
  ChartMesh c;
  c.faces = faces;
  std::unordered_map<int, int> local;
  local.reserve(faces.size() * 2);
  c.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      int const v = mesh.F(faces[i], k);
      auto [it, inserted] = local.emplace(weld[v], static_cast<int>(c.vertex_source.size()));
      if (inserted) c.vertex_source.push_back(v);
      c.F(static_cast<Eigen::Index>(i), k) = it->second;
    }
  }
  c.V.resize(static_cast<Eigen::Index>(c.vertex_source.size()), 3);
  for (size_t i = 0; i < c.vertex_source.size(); ++i) {
    c.V.row(static_cast<Eigen::Index>(i)) = mesh.V.row(c.vertex_source[i]);
  }
  return c;
}

DiskTopology diskTopology(ChartMesh const& chart) {
  DiskTopology t;
  int const nf = static_cast<int>(chart.F.rows());
  int const nv = static_cast<int>(chart.V.rows());
  if (nf == 0) return t;
  // Undirected edges with their incident half-edges.
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> edges;  // -> (face, corner)
  for (int f = 0; f < nf; ++f) {
    for (int i = 0; i < 3; ++i) {
      int a = chart.F(f, (i + 1) % 3), b = chart.F(f, (i + 2) % 3);
      edges[{std::min(a, b), std::max(a, b)}].push_back({f, i});
    }
  }
  // Components over manifold edges.
  std::vector<int> parent(nf);
  for (int f = 0; f < nf; ++f) parent[f] = f;
  std::function<int(int)> find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::unordered_map<int, std::vector<int>> boundary_out;  // vertex -> boundary half-edge targets
  int boundary_edges = 0;
  bool non_manifold = false;
  for (auto const& [key, inc] : edges) {
    if (inc.size() == 2) {
      parent[find(inc[0].first)] = find(inc[1].first);
    } else if (inc.size() == 1) {
      ++boundary_edges;
      auto [f, i] = inc[0];
      boundary_out[chart.F(f, (i + 1) % 3)].push_back(chart.F(f, (i + 2) % 3));
    } else {
      non_manifold = true;
    }
  }
  for (int f = 0; f < nf; ++f) t.components += (find(f) == f);
  t.euler = nv - static_cast<int>(edges.size()) + nf;
  // Boundary loops. On a manifold boundary every boundary vertex has exactly one outgoing boundary
  // half-edge, so the loops are the cycles of that permutation. A vertex with several (a pinch) counts
  // as an extra loop each, so such a chart is never taken for a disk.
  int pinches = 0;
  std::unordered_map<int, int> next;
  for (auto const& [v, outs] : boundary_out) {
    pinches += static_cast<int>(outs.size()) - 1;
    next[v] = outs[0];
  }
  int loops = 0;
  std::unordered_map<int, bool> seen;
  for (auto const& [start, unused] : next) {
    if (seen[start]) continue;
    ++loops;
    int v = start;
    while (!seen[v]) {
      seen[v] = true;
      auto it = next.find(v);
      if (it == next.end()) break;
      v = it->second;
    }
  }
  t.boundary_loops = loops + pinches + (non_manifold ? 1 : 0);
  return t;
}

ChartSet compactCharts(std::vector<int> face_chart) {
  std::unordered_map<int, int> remap;
  for (int& c : face_chart) {
    auto [it, inserted] = remap.emplace(c, static_cast<int>(remap.size()));
    c = it->second;
  }
  ChartSet s;
  s.count = static_cast<int>(remap.size());
  s.face_chart = std::move(face_chart);
  return s;
}

ChartSet chartsFromComponents(Mesh const& mesh) {
  FaceAdjacency adj = faceAdjacency(mesh);
  ChartSet s;
  s.face_chart = faceComponents(adj, &s.count);
  return s;
}

Result<ChartSet> chartsFromUvIslands(Mesh const& mesh) {
  if (!mesh.hasUV()) return invalidArgument("charts: --charts uv needs TEXCOORD_0 on the mesh");
  FaceAdjacency adj = faceAdjacency(mesh, {}, /*uv_seams=*/true);
  ChartSet s;
  s.face_chart = faceComponents(adj, &s.count);
  return s;
}

Result<ChartSet> chartsFromAttribute(Mesh const& mesh, std::string const& name) {
  auto it = mesh.attributes.find(name);
  if (it == mesh.attributes.end()) {
    return invalidArgument("charts: the mesh has no vertex attribute '" + name + "'");
  }
  Eigen::MatrixXd const& a = it->second;
  std::vector<int> fc(mesh.numFaces());
  for (int f = 0; f < mesh.numFaces(); ++f) {
    double const v = a(mesh.F(f, 0), 0);
    if (!std::isfinite(v)) {
      return invalidArgument("charts: attribute '" + name + "' is not finite at vertex " +
                             std::to_string(mesh.F(f, 0)));
    }
    fc[f] = static_cast<int>(std::lround(v));
  }
  // Faces of one attribute value that are not connected become separate charts.
  FaceAdjacency adj = faceAdjacency(mesh);
  int const nf = mesh.numFaces();
  for (int f = 0; f < nf; ++f) {
    for (int i = 0; i < 3; ++i) {
      int g = adj.neighbour[f][i];
      if (g >= 0 && fc[g] != fc[f]) adj.neighbour[f][i] = -1;
    }
  }
  ChartSet s;
  s.face_chart = faceComponents(adj, &s.count);
  return s;
}

namespace {

// Splits the faces of one connected region in two by simultaneous Dijkstra growth (on face-centroid
// distances) from the two faces farthest apart. Returns the part label (0/1) per face of `faces`.
std::vector<int> splitInTwo(Mesh const& mesh, FaceAdjacency const& adj, std::vector<int> const& faces,
                            std::vector<int> const& local_of) {
  int const n = static_cast<int>(faces.size());
  std::vector<Eigen::Vector3d> centroid(n);
  for (int i = 0; i < n; ++i) {
    int f = faces[i];
    centroid[i] = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2)))
                      .transpose() / 3.0;
  }
  using Item = std::pair<double, int>;
  auto dijkstra = [&](std::vector<int> const& seeds, std::vector<int>* label) {
    std::vector<double> dist(n, INFINITY);
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
    for (size_t s = 0; s < seeds.size(); ++s) {
      dist[seeds[s]] = 0;
      if (label) (*label)[seeds[s]] = static_cast<int>(s);
      pq.push({0.0, seeds[s]});
    }
    while (!pq.empty()) {
      auto [d, i] = pq.top();
      pq.pop();
      if (d > dist[i]) continue;
      for (int k = 0; k < 3; ++k) {
        int g = adj.neighbour[faces[i]][k];
        if (g < 0) continue;
        int j = local_of[g];
        if (j < 0) continue;
        double nd = d + (centroid[i] - centroid[j]).norm();
        if (nd < dist[j] || (nd == dist[j] && label && (*label)[j] > (*label)[i])) {
          dist[j] = nd;
          if (label) (*label)[j] = (*label)[i];
          pq.push({nd, j});
        }
      }
    }
    return dist;
  };
  auto farthest = [&](std::vector<double> const& d) {
    int best = 0;
    for (int i = 1; i < n; ++i) {
      if (std::isfinite(d[i]) && d[i] > d[best]) best = i;
    }
    return best;
  };
  int a = farthest(dijkstra({0}, nullptr));
  int b = farthest(dijkstra({a}, nullptr));
  if (a == b) b = (a + 1) % n;
  std::vector<int> label(n, -1);
  dijkstra({a, b}, &label);
  for (int& l : label) {
    if (l < 0) l = 0;  // unreachable faces (should not happen in a connected region)
  }
  return label;
}

}  // namespace

ChartSet makeDisks(Mesh const& mesh, ChartSet const& charts) {
  std::vector<int> const weld = weldByPosition(mesh);
  FaceAdjacency const adj = faceAdjacency(mesh, weld);
  std::vector<int> fc = charts.face_chart;
  int next_id = charts.count;
  std::vector<std::vector<int>> work = chartFaceLists(charts);
  std::vector<int> local_of(mesh.numFaces(), -1);
  while (!work.empty()) {
    std::vector<int> faces = std::move(work.back());
    work.pop_back();
    if (faces.size() <= 1) continue;
    ChartMesh cm = extractChart(mesh, weld, faces);
    DiskTopology t = diskTopology(cm);
    if (t.isDisk()) continue;
    for (size_t i = 0; i < faces.size(); ++i) local_of[faces[i]] = static_cast<int>(i);
    std::vector<std::vector<int>> parts;
    if (t.components > 1) {
      // Split into connected components (across manifold edges inside the chart).
      std::vector<int> comp(faces.size(), -1);
      int nc = 0;
      for (size_t s = 0; s < faces.size(); ++s) {
        if (comp[s] >= 0) continue;
        std::vector<int> stack{static_cast<int>(s)};
        comp[s] = nc;
        while (!stack.empty()) {
          int i = stack.back();
          stack.pop_back();
          for (int k = 0; k < 3; ++k) {
            int g = adj.neighbour[faces[i]][k];
            if (g >= 0 && local_of[g] >= 0 && comp[local_of[g]] < 0) {
              comp[local_of[g]] = nc;
              stack.push_back(local_of[g]);
            }
          }
        }
        ++nc;
      }
      parts.resize(nc);
      for (size_t i = 0; i < faces.size(); ++i) parts[comp[i]].push_back(faces[i]);
    } else {
      std::vector<int> label = splitInTwo(mesh, adj, faces, local_of);
      parts.resize(2);
      for (size_t i = 0; i < faces.size(); ++i) parts[label[i]].push_back(faces[i]);
      if (parts[0].empty() || parts[1].empty()) {
        // Degenerate split: peel one face off so progress is guaranteed.
        parts[0] = {faces[0]};
        parts[1].assign(faces.begin() + 1, faces.end());
      }
    }
    for (int f : faces) local_of[f] = -1;
    for (size_t p = 1; p < parts.size(); ++p) {
      for (int f : parts[p]) fc[f] = next_id;
      ++next_id;
    }
    for (auto& p : parts) work.push_back(std::move(p));
  }
  return compactCharts(std::move(fc));
}

}  // namespace sigparam
