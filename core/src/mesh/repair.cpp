#include "sigparam/mesh/repair.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numeric>
#include <unordered_set>

#include "sigparam/mesh/gltf_io.h"
#include "sigparam/mesh/topology.h"

namespace sigparam {
namespace {

PositionKey keyOf(double x, double y, double z) { return positionKey(x, y, z); }

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int a) {
    while (parent[a] != a) {
      parent[a] = parent[parent[a]];
      a = parent[a];
    }
    return a;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// Appends vertex copies to the mesh: row src of V/UV/attributes copied, position replaced.
class VertexAppender {
 public:
  explicit VertexAppender(Mesh& mesh) : mesh_(mesh) {}
  // A position near p, displaced by float32 ulps along its largest coordinate, used by no vertex.
  Eigen::Vector3d freshPosition(Eigen::Vector3d const& p) {
    if (!used_ready_) {  // built on first use: most meshes never need it
      used_.reserve(static_cast<size_t>(mesh_.numVertices()) * 2);
      for (int v = 0; v < mesh_.numVertices(); ++v)
        used_.insert(keyOf(mesh_.V(v, 0), mesh_.V(v, 1), mesh_.V(v, 2)));
      used_ready_ = true;
    }
    int axis = 0;
    for (int i = 1; i < 3; ++i)
      if (std::abs(p[i]) > std::abs(p[axis])) axis = i;
    float x = static_cast<float>(p[axis]);
    Eigen::Vector3d q = p;
    for (int step = 0; step < 1 << 20; ++step) {
      x = std::nextafter(x, std::numeric_limits<float>::infinity());
      q[axis] = static_cast<double>(x);
      if (used_.insert(keyOf(q[0], q[1], q[2])).second) return q;
    }
    return q;  // unreachable in practice (2^20 copies of one vertex)
  }
  int add(int src, Eigen::Vector3d const& pos) {
    sources_.push_back(src);
    positions_.push_back(pos);
    return mesh_.numVertices() + static_cast<int>(sources_.size()) - 1;
  }
  int added() const { return static_cast<int>(sources_.size()); }
  void commit() {
    int const n0 = mesh_.numVertices();
    int const k = added();
    if (k == 0) return;
    bool const uv = mesh_.UV.rows() == n0 && n0 > 0;
    mesh_.V.conservativeResize(n0 + k, 3);
    if (uv) mesh_.UV.conservativeResize(n0 + k, 2);
    for (int i = 0; i < k; ++i) {
      mesh_.V.row(n0 + i) = positions_[i].transpose();
      if (uv) mesh_.UV.row(n0 + i) = mesh_.UV.row(sources_[i]);
    }
    for (auto& [name, a] : mesh_.attributes) {
      Eigen::MatrixXd b(n0 + k, a.cols());
      b.topRows(n0) = a;
      for (int i = 0; i < k; ++i) b.row(n0 + i) = a.row(sources_[i]);
      a = std::move(b);
    }
    sources_.clear();
    positions_.clear();
  }

 private:
  Mesh& mesh_;
  std::unordered_set<PositionKey, PositionKeyHash> used_;
  bool used_ready_ = false;
  std::vector<int> sources_;
  std::vector<Eigen::Vector3d> positions_;
};

// Splits every welded vertex into one copy per fan of faces (faces connected through manifold
// edges around it). Returns the number of welded vertices that had more than one fan; adds the
// number of manifold-violating edges to *nm_edges.
int splitFans(Mesh& mesh, int* nm_edges, int* added, std::vector<int> const* weld_in = nullptr) {
  int const nf = mesh.numFaces();
  std::vector<int> const weld = weld_in ? *weld_in : weldByPosition(mesh);
  std::vector<EdgeSide> he = sortedEdgeSides(mesh, weld);
  UnionFind uf(3 * nf);
  size_t i = 0;
  while (i < he.size()) {
    size_t j = i;
    while (j < he.size() && he[j].key == he[i].key) ++j;
    if (j - i == 2 && he[i].face != he[i + 1].face) {
      int f = he[i].face, g = he[i + 1].face;
      int p1 = (he[i].corner + 1) % 3, p2 = (he[i].corner + 2) % 3;
      int q1 = (he[i + 1].corner + 1) % 3, q2 = (he[i + 1].corner + 2) % 3;
      if (weld[mesh.F(f, p1)] != weld[mesh.F(g, q1)]) std::swap(q1, q2);
      uf.unite(3 * f + p1, 3 * g + q1);
      uf.unite(3 * f + p2, 3 * g + q2);
    } else if (j - i > 2) {
      ++*nm_edges;
    }
    i = j;
  }
  // Corners sorted by (welded vertex, class root, corner): bucketed by welded vertex (counting
  // sort), each small bucket then sorted by root.
  int const nv = mesh.numVertices();
  std::vector<int> root(3 * nf);
  for (int c = 0; c < 3 * nf; ++c) root[c] = uf.find(c);
  std::vector<int> corner_weld(3 * nf);  // fixed before F is rewritten below
  for (int c = 0; c < 3 * nf; ++c) corner_weld[c] = weld[mesh.F(c / 3, c % 3)];
  auto weldOf = [&](int c) { return corner_weld[c]; };
  std::vector<int> start(nv + 1, 0);
  for (int c = 0; c < 3 * nf; ++c) ++start[corner_weld[c] + 1];
  for (int v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<int> corners(3 * nf);
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int c = 0; c < 3 * nf; ++c) corners[fill[corner_weld[c]]++] = c;  // ascending c per bucket
  }
  for (int v = 0; v < nv; ++v) {
    auto b = corners.begin() + start[v], e = corners.begin() + start[v + 1];
    bool multi_root = false;
    for (auto it = b; it != e; ++it) multi_root |= root[*it] != root[*b];
    if (multi_root)
      std::stable_sort(b, e, [&](int x, int y) { return root[x] < root[y]; });
  }
  VertexAppender app(mesh);
  int nm_vertices = 0;
  std::vector<std::pair<int, int>> remap;  // (original vertex, copy) within one class
  size_t s = 0;
  while (s < corners.size()) {
    size_t e = s;
    int const w = weldOf(corners[s]);
    while (e < corners.size() && weldOf(corners[e]) == w) ++e;
    // Classes inside [s, e): the first (smallest root = smallest corner) keeps the vertices.
    bool multi = false;
    size_t a = s;
    bool first = true;
    while (a < e) {
      size_t b = a;
      while (b < e && root[corners[b]] == root[corners[a]]) ++b;
      if (!first) {
        multi = true;
        Eigen::Vector3d p = mesh.V.row(w).transpose();
        Eigen::Vector3d q = app.freshPosition(p);
        remap.clear();
        for (size_t k = a; k < b; ++k) {
          int const c = corners[k];
          int const v = mesh.F(c / 3, c % 3);
          int copy = -1;
          for (auto const& [orig, cp] : remap)
            if (orig == v) copy = cp;
          if (copy < 0) {
            copy = app.add(v, q);
            remap.emplace_back(v, copy);
          }
          mesh.F(c / 3, c % 3) = copy;
        }
      }
      first = false;
      a = b;
    }
    if (multi) ++nm_vertices;
    s = e;
  }
  *added += app.added();
  app.commit();
  return nm_vertices;
}

// Faces that sit on an edge with more than two faces, beyond the first two of that edge.
std::vector<int> excessFaces(Mesh const& mesh) {
  std::vector<int> weld = weldByPosition(mesh);
  std::vector<EdgeSide> he = sortedEdgeSides(mesh, weld);
  std::vector<int> out;
  size_t i = 0;
  while (i < he.size()) {
    size_t j = i;
    while (j < he.size() && he[j].key == he[i].key) ++j;
    if (j - i > 2)
      for (size_t k = i + 2; k < j; ++k) out.push_back(he[k].face);
    i = j;
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

Status validateMesh(Mesh const& mesh, std::string_view name) {
  std::string const n(name);
  int const nv = mesh.numVertices();
  for (int v = 0; v < nv; ++v)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(mesh.V(v, k)))
        return invalidArgument(n + ": vertex " + std::to_string(v) +
                               " has a non-finite coordinate (" + num(mesh.V(v, k)) + ")");
  for (int f = 0; f < mesh.numFaces(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.F(f, k) < 0 || mesh.F(f, k) >= nv)
        return invalidArgument(n + ": face " + std::to_string(f) + ": vertex index " +
                               std::to_string(mesh.F(f, k)) + " out of range (vertex count " +
                               std::to_string(nv) + ")");
  if (mesh.UV.rows() != 0 && mesh.UV.rows() != nv)
    return invalidArgument(n + ": UV has " + std::to_string(mesh.UV.rows()) + " rows, expected " +
                           std::to_string(nv));
  for (auto const& [attr, a] : mesh.attributes)
    if (a.rows() != nv)
      return invalidArgument(n + ": attribute " + attr + " has " + std::to_string(a.rows()) +
                             " rows, expected " + std::to_string(nv));
  if (!mesh.face_primitive.empty() && static_cast<int>(mesh.face_primitive.size()) != mesh.numFaces())
    return invalidArgument(n + ": face_primitive has " + std::to_string(mesh.face_primitive.size()) +
                           " entries, expected " + std::to_string(mesh.numFaces()));
  return Status::ok();
}

Result<RepairReport> repairMesh(Mesh& mesh, RepairOptions const& options) {
  if (Status s = validateMesh(mesh); !s) return s;
  RepairReport rep;

  // 1. Degenerate and duplicate faces.
  std::vector<int> weld = weldByPosition(mesh);  // valid while no vertex is added
  {
    double const diag = boundingBoxDiagonal(mesh);
    double const tol = options.zero_area_tolerance * diag * diag;
    std::unordered_set<PositionKey, PositionKeyHash> seen;  // sorted welded triples (reusing the key type)
    if (options.drop_duplicate_faces) seen.reserve(static_cast<size_t>(mesh.numFaces()));
    int const nf = mesh.numFaces();
    std::vector<int> keep;
    keep.reserve(nf);
    for (int f = 0; f < nf; ++f) {
      int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
      if (a == b || b == c || a == c || weld[a] == weld[b] || weld[b] == weld[c] ||
          weld[a] == weld[c]) {
        ++rep.repeated_vertex_faces;
        ++rep.zero_area_faces;
        continue;
      }
      double const area = faceArea(mesh, f);
      if (!(area > 0) || area < tol) {
        ++rep.zero_area_faces;
        continue;
      }
      if (options.drop_duplicate_faces) {
        std::array<uint64_t, 3> t = {uint64_t(weld[a]), uint64_t(weld[b]), uint64_t(weld[c])};
        std::sort(t.begin(), t.end());
        if (!seen.insert(PositionKey{t[0], t[1], t[2]}).second) {
          ++rep.duplicate_faces;
          continue;
        }
      }
      keep.push_back(f);
    }
    if (static_cast<int>(keep.size()) != nf) {
      MatrixX3i F(static_cast<int>(keep.size()), 3);
      std::vector<int> fp;
      for (size_t i = 0; i < keep.size(); ++i) {
        F.row(static_cast<int>(i)) = mesh.F.row(keep[i]);
        if (!mesh.face_primitive.empty()) fp.push_back(mesh.face_primitive[keep[i]]);
      }
      mesh.F = std::move(F);
      if (!mesh.face_primitive.empty()) mesh.face_primitive = std::move(fp);
    }
    if (rep.zero_area_faces > 0)
      rep.warnings.push_back("dropped " + std::to_string(rep.zero_area_faces) +
                             " zero-area faces (area < " + num(options.zero_area_tolerance) +
                             " x bbox diagonal^2; " + std::to_string(rep.repeated_vertex_faces) +
                             " of them with a repeated vertex)");
    if (rep.duplicate_faces > 0)
      rep.warnings.push_back("dropped " + std::to_string(rep.duplicate_faces) +
                             " duplicate faces (same three vertices as an earlier face)");
    if (mesh.numFaces() == 0 && options.require_faces) {
      return invalidArgument("no triangles left after dropping " +
                             std::to_string(rep.zero_area_faces) + " zero-area and " +
                             std::to_string(rep.duplicate_faces) + " duplicate faces");
    }
  }

  // 2. Non-manifold edges and vertices.
  if (options.split_non_manifold && mesh.numFaces() > 0) {
    int nm_edges = 0;
    rep.non_manifold_vertices = splitFans(mesh, &nm_edges, &rep.vertices_added, &weld);
    rep.non_manifold_edges = nm_edges;
    // Pathological configurations can leave an edge shared by > 2 faces (its faces joined around
    // both ends by other paths): give the excess faces private vertices, then split fans again.
    // Splitting only separates faces, so edges can keep > 2 faces only if some had them before.
    for (int round = 0; round < 64 && nm_edges > 0; ++round) {
      std::vector<int> excess = excessFaces(mesh);
      if (excess.empty()) break;
      VertexAppender app(mesh);
      for (int f : excess) {
        for (int k = 0; k < 3; ++k) {
          int const v = mesh.F(f, k);
          mesh.F(f, k) = app.add(v, app.freshPosition(mesh.V.row(v).transpose()));
        }
      }
      rep.faces_detached += static_cast<int>(excess.size());
      rep.vertices_added += app.added();
      app.commit();
      int ignored = 0;
      splitFans(mesh, &ignored, &rep.vertices_added);
    }
    if (rep.non_manifold_edges > 0 || rep.non_manifold_vertices > 0 || rep.faces_detached > 0) {
      std::string w = "split non-manifold geometry: " + std::to_string(rep.non_manifold_edges) +
                      " edges with more than two faces, " +
                      std::to_string(rep.non_manifold_vertices) +
                      " vertices with more than one fan; " + std::to_string(rep.vertices_added) +
                      " vertex copies added (displaced by float32 ulps so they do not weld)";
      if (rep.faces_detached > 0)
        w += ", " + std::to_string(rep.faces_detached) + " faces detached";
      rep.warnings.push_back(w);
    }
  }

  // 3. Statistics of the welded topology (seams are kept, not merged).
  {
    int const nv = mesh.numVertices();
    if (static_cast<int>(weld.size()) != nv) weld = weldByPosition(mesh);
    std::vector<char> referenced(nv, 0);
    for (int f = 0; f < mesh.numFaces(); ++f)
      for (int k = 0; k < 3; ++k) referenced[mesh.F(f, k)] = 1;
    std::vector<int> group(nv, 0);
    for (int v = 0; v < nv; ++v)
      if (referenced[v]) ++group[weld[v]];
    for (int v = 0; v < nv; ++v) {
      if (!referenced[v]) ++rep.unreferenced_vertices;
      if (group[v] > 0) ++rep.welded_vertices;
      if (group[v] > 1) rep.seam_vertices += group[v];
    }
    if (rep.seam_vertices > 0) {
      FaceAdjacency adj = faceAdjacency(mesh, weld);
      for (int f = 0; f < mesh.numFaces(); ++f) {
        for (int i = 0; i < 3; ++i) {
          int const g = adj.neighbour[f][i];
          if (g <= f) continue;
          int const j = adj.neighbour_edge[f][i];
          int a1 = mesh.F(f, (i + 1) % 3), a2 = mesh.F(f, (i + 2) % 3);
          int b1 = mesh.F(g, (j + 1) % 3), b2 = mesh.F(g, (j + 2) % 3);
          if (!((a1 == b1 && a2 == b2) || (a1 == b2 && a2 == b1))) ++rep.seam_edges;
        }
      }
      rep.warnings.push_back(std::to_string(rep.seam_vertices) +
                             " vertices share their position with another vertex: welded into " +
                             std::to_string(rep.welded_vertices) +
                             " surface points for topology, " + std::to_string(rep.seam_edges) +
                             " seam edges kept");
    }
    if (rep.unreferenced_vertices > 0)
      rep.warnings.push_back(std::to_string(rep.unreferenced_vertices) +
                             " vertices are used by no face (kept)");
  }
  return rep;
}

Status repairLoadedMesh(LoadedMesh& loaded, RepairOptions const& options, std::string_view name) {
  Result<RepairReport> r = repairMesh(loaded.mesh, options);
  if (!r) return Status(r.status().code(), std::string(name) + ": " + r.status().message());
  loaded.repair = std::move(r.value());
  for (auto const& w : loaded.repair.warnings) loaded.warnings.push_back(w);
  return Status::ok();
}

}  // namespace sigparam
