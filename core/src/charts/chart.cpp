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
  // Half-edges sorted by their undirected edge: the sides of one edge are consecutive.
  struct Side {
    uint64_t key;
    int face, corner;
  };
  std::vector<Side> sides;
  sides.reserve(static_cast<size_t>(nf) * 3);
  for (int f = 0; f < nf; ++f) {
    for (int i = 0; i < 3; ++i) {
      uint32_t a = static_cast<uint32_t>(chart.F(f, (i + 1) % 3));
      uint32_t b = static_cast<uint32_t>(chart.F(f, (i + 2) % 3));
      if (a > b) std::swap(a, b);
      sides.push_back({(uint64_t{a} << 32) | b, f, i});
    }
  }
  std::sort(sides.begin(), sides.end(), [](Side const& l, Side const& r) {
    return l.key != r.key ? l.key < r.key : (l.face != r.face ? l.face < r.face : l.corner < r.corner);
  });
  // Components over manifold edges.
  std::vector<int> parent(nf);
  for (int f = 0; f < nf; ++f) parent[f] = f;
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  // Per vertex: its outgoing boundary half-edges' targets (first one, and how many).
  std::vector<int> next(static_cast<size_t>(nv), -1), outs(static_cast<size_t>(nv), 0);
  int edges = 0;
  bool non_manifold = false;
  for (size_t i = 0; i < sides.size();) {
    size_t j = i;
    while (j < sides.size() && sides[j].key == sides[i].key) ++j;
    ++edges;
    if (j - i == 2) {
      parent[find(sides[i].face)] = find(sides[i + 1].face);
    } else if (j - i == 1) {
      int const from = chart.F(sides[i].face, (sides[i].corner + 1) % 3);
      int const to = chart.F(sides[i].face, (sides[i].corner + 2) % 3);
      if (outs[static_cast<size_t>(from)]++ == 0) next[static_cast<size_t>(from)] = to;
    } else {
      non_manifold = true;
    }
    i = j;
  }
  for (int f = 0; f < nf; ++f) t.components += (find(f) == f);
  t.euler = nv - edges + nf;
  // Boundary loops. On a manifold boundary every boundary vertex has exactly one outgoing boundary
  // half-edge, so the loops are the cycles of that permutation. A vertex with several (a pinch) counts
  // as an extra loop each, so such a chart is never taken for a disk.
  int pinches = 0, loops = 0;
  std::vector<char> seen(static_cast<size_t>(nv), 0);
  for (int v = 0; v < nv; ++v) {
    if (outs[static_cast<size_t>(v)] > 0) pinches += outs[static_cast<size_t>(v)] - 1;
  }
  for (int start = 0; start < nv; ++start) {
    if (outs[static_cast<size_t>(start)] == 0 || seen[static_cast<size_t>(start)]) continue;
    ++loops;
    for (int v = start; v >= 0 && !seen[static_cast<size_t>(v)]; v = next[static_cast<size_t>(v)]) {
      seen[static_cast<size_t>(v)] = 1;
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

std::vector<std::vector<int>> splitIntoDisks(Mesh const& mesh, std::vector<int> const& weld,
                                             FaceAdjacency const& adj, std::vector<int> faces) {
  std::vector<std::vector<int>> disks;
  std::vector<std::vector<int>> work;
  work.push_back(std::move(faces));
  std::vector<int> local_of(static_cast<size_t>(mesh.numFaces()), -1);
  while (!work.empty()) {
    std::vector<int> faces = std::move(work.back());
    work.pop_back();
    if (faces.empty()) continue;
    DiskTopology const t = faces.size() == 1 ? DiskTopology{1, 1, 1} : diskTopology(extractChart(mesh, weld, faces));
    if (t.isDisk()) {
      disks.push_back(std::move(faces));
      continue;
    }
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
    for (auto& p : parts) work.push_back(std::move(p));
  }
  return disks;
}

ChartSet makeDisks(Mesh const& mesh, ChartSet const& charts) {
  std::vector<int> const weld = weldByPosition(mesh);
  FaceAdjacency const adj = faceAdjacency(mesh, weld);
  std::vector<int> fc = charts.face_chart;
  int next_id = charts.count;
  std::vector<std::vector<int>> lists = chartFaceLists(charts);
  for (auto& faces : lists) {
    if (faces.size() <= 1) continue;
    std::vector<std::vector<int>> disks = splitIntoDisks(mesh, weld, adj, std::move(faces));
    // The piece holding the chart's first face keeps its id (compactCharts renumbers anyway).
    for (size_t p = 1; p < disks.size(); ++p) {
      for (int f : disks[p]) fc[f] = next_id;
      ++next_id;
    }
  }
  return compactCharts(std::move(fc));
}

}  // namespace sigparam
