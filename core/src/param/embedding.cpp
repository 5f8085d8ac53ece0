// Disk topology checks, Floater's mean-value embedding and the embedding validity check.
// Floater, "Mean value coordinates", CAGD 2003 (positive weights, so Tutte's theorem gives an embedding
// for a convex boundary).
#include "sigparam/param/embedding.h"

#include <Eigen/Geometry>
#include <Eigen/SparseLU>
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <string>

namespace sigparam {
namespace {

struct HalfEdgeRec {
  int lo, hi;   // undirected key
  int from, to; // direction in its face
  int face;
  bool operator<(HalfEdgeRec const& o) const {
    if (lo != o.lo) return lo < o.lo;
    if (hi != o.hi) return hi < o.hi;
    return face < o.face;
  }
};

std::vector<HalfEdgeRec> sortedHalfEdges(MatrixX3i const& F) {
  std::vector<HalfEdgeRec> he;
  int const nf = static_cast<int>(F.rows());
  he.reserve(static_cast<size_t>(nf) * 3);
  for (int f = 0; f < nf; ++f)
    for (int i = 0; i < 3; ++i) {
      int const a = F(f, i), b = F(f, (i + 1) % 3);
      he.push_back({std::min(a, b), std::max(a, b), a, b, f});
    }
  std::sort(he.begin(), he.end());
  return he;
}

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

inline double orient(double ax, double ay, double bx, double by, double cx, double cy) {
  return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

}  // namespace

Result<std::vector<std::vector<int>>> boundaryLoops(MatrixX3i const& F, int num_vertices) {
  std::vector<HalfEdgeRec> const he = sortedHalfEdges(F);
  std::vector<int> next(num_vertices, -1);  // boundary half-edge from v
  std::vector<std::pair<int, int>> boundary;
  for (size_t i = 0; i < he.size();) {
    size_t j = i;
    while (j < he.size() && he[j].lo == he[i].lo && he[j].hi == he[i].hi) ++j;
    size_t const count = j - i;
    if (count > 2)
      return invalidArgument("chart: non-manifold edge (" + std::to_string(he[i].lo) + ", " +
                             std::to_string(he[i].hi) + ")");
    if (count == 2 && he[i].from == he[i + 1].from)
      return invalidArgument("chart: inconsistently oriented faces at edge (" +
                             std::to_string(he[i].lo) + ", " + std::to_string(he[i].hi) + ")");
    if (count == 1) {
      int const a = he[i].from, b = he[i].to;
      if (next[a] != -1)
        return invalidArgument("chart: non-manifold boundary vertex " + std::to_string(a));
      next[a] = b;
      boundary.emplace_back(a, b);
    }
    i = j;
  }
  std::sort(boundary.begin(), boundary.end());
  std::vector<char> visited(num_vertices, 0);
  std::vector<std::vector<int>> loops;
  for (auto const& [a, b] : boundary) {
    if (visited[a]) continue;
    std::vector<int> loop;
    int v = a;
    while (!visited[v]) {
      visited[v] = 1;
      loop.push_back(v);
      v = next[v];
      if (v < 0) return internalError("chart: open boundary chain");
    }
    if (v != a) return invalidArgument("chart: boundary loops share a vertex");
    loops.push_back(std::move(loop));
  }
  return loops;
}

Result<std::vector<int>> checkDiskTopology(MatrixX3i const& F, int num_vertices) {
  int const nf = static_cast<int>(F.rows());
  if (nf == 0) return invalidArgument("chart: no faces");
  std::vector<char> used(num_vertices, 0);
  for (int f = 0; f < nf; ++f)
    for (int i = 0; i < 3; ++i) {
      int const v = F(f, i);
      if (v < 0 || v >= num_vertices) return invalidArgument("chart: vertex index out of range");
      used[v] = 1;
    }
  for (int v = 0; v < num_vertices; ++v)
    if (!used[v]) return invalidArgument("chart: vertex " + std::to_string(v) + " is unused");

  auto loops = boundaryLoops(F, num_vertices);
  if (!loops) return loops.status();
  if (loops->empty()) return invalidArgument("chart is not a disk: it has no boundary (closed surface)");
  if (loops->size() != 1)
    return invalidArgument("chart is not a disk: it has " + std::to_string(loops->size()) +
                           " boundary loops (holes)");

  // Edges, connectivity and vertex-manifoldness (corners around each vertex must form one fan).
  std::vector<HalfEdgeRec> const he = sortedHalfEdges(F);
  UnionFind vertices(num_vertices);
  UnionFind corners(3 * nf);
  auto cornerOf = [&](int f, int v) {
    for (int i = 0; i < 3; ++i)
      if (F(f, i) == v) return 3 * f + i;
    return -1;
  };
  int edges = 0;
  for (size_t i = 0; i < he.size();) {
    size_t j = i;
    while (j < he.size() && he[j].lo == he[i].lo && he[j].hi == he[i].hi) ++j;
    ++edges;
    vertices.unite(he[i].lo, he[i].hi);
    if (j - i == 2) {
      int const f = he[i].face, g = he[i + 1].face;
      corners.unite(cornerOf(f, he[i].lo), cornerOf(g, he[i].lo));
      corners.unite(cornerOf(f, he[i].hi), cornerOf(g, he[i].hi));
    }
    i = j;
  }
  for (int v = 1; v < num_vertices; ++v)
    if (vertices.find(v) != vertices.find(0)) return invalidArgument("chart is not connected");
  std::vector<int> fan(num_vertices, -1);
  for (int f = 0; f < nf; ++f)
    for (int i = 0; i < 3; ++i) {
      int const v = F(f, i), c = corners.find(3 * f + i);
      if (fan[v] == -1) fan[v] = c;
      else if (fan[v] != c)
        return invalidArgument("chart: non-manifold vertex " + std::to_string(v));
    }
  int const euler = num_vertices - edges + nf;
  if (euler != 1)
    return invalidArgument("chart is not a disk: Euler characteristic " + std::to_string(euler) +
                           " (expected 1)");
  return std::move((*loops)[0]);
}

Result<MatrixX2d> tutteEmbedding(MatrixX3i const& F, MatrixX3d const& V) {
  int const nv = static_cast<int>(V.rows());
  int const nf = static_cast<int>(F.rows());
  auto loop = checkDiskTopology(F, nv);
  if (!loop) return loop.status();
  std::vector<int> const& b = *loop;
  MatrixX2d uv = MatrixX2d::Zero(nv, 2);

  // Boundary on the unit circle by 3-D arc length, counter-clockwise (faces lie left of the loop).
  int const nb = static_cast<int>(b.size());
  std::vector<double> cum(nb + 1, 0);
  for (int k = 0; k < nb; ++k)
    cum[k + 1] = cum[k] + (V.row(b[(k + 1) % nb]) - V.row(b[k])).norm();
  double const total = cum[nb];
  std::vector<int> index(nv, -1);  // interior unknown index, -1 on the boundary
  std::vector<char> on_boundary(nv, 0);
  for (int k = 0; k < nb; ++k) {
    double const t = total > 0 ? cum[k] / total : static_cast<double>(k) / nb;
    double const angle = 2 * M_PI * t;
    uv(b[k], 0) = std::cos(angle);
    uv(b[k], 1) = std::sin(angle);
    on_boundary[b[k]] = 1;
  }
  int ni = 0;
  for (int v = 0; v < nv; ++v)
    if (!on_boundary[v]) index[v] = ni++;
  if (ni == 0) return uv;

  // Mean-value weights: face (i, j, k) with angle θ at i adds tan(θ/2)/|p_j − p_i| to w_ij and
  // tan(θ/2)/|p_k − p_i| to w_ik. tan(θ/2) = |e1×e2| / (|e1||e2| + e1·e2).
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<size_t>(nf) * 6);
  std::vector<double> diag(nv, 0);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(ni, 2);
  bool degenerate = false;
  for (int pass = 0; pass < 2; ++pass) {
    trip.clear();
    std::fill(diag.begin(), diag.end(), 0);
    rhs.setZero();
    for (int f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) {
        int const i = F(f, c), j = F(f, (c + 1) % 3), k = F(f, (c + 2) % 3);
        if (on_boundary[i]) continue;
        double wij, wik;
        if (pass == 0) {
          Eigen::Vector3d const e1 = (V.row(j) - V.row(i)).transpose();
          Eigen::Vector3d const e2 = (V.row(k) - V.row(i)).transpose();
          double const l1 = e1.norm(), l2 = e2.norm();
          double const t = e1.cross(e2).norm() / (l1 * l2 + e1.dot(e2));
          wij = t / l1;
          wik = t / l2;
          if (!std::isfinite(wij) || !std::isfinite(wik) || !(wij > 0) || !(wik > 0))
            degenerate = true;
        } else {
          wij = wik = 0.5;  // uniform (Tutte) weights: each interior edge gets 1 from its two faces
        }
        for (auto [n, w] : {std::pair<int, double>{j, wij}, std::pair<int, double>{k, wik}}) {
          diag[i] += w;
          if (on_boundary[n]) {
            rhs(index[i], 0) += w * uv(n, 0);
            rhs(index[i], 1) += w * uv(n, 1);
          } else {
            trip.emplace_back(index[i], index[n], -w);
          }
        }
      }
    if (pass == 0 && !degenerate) break;
    if (pass == 1) break;
  }
  for (int v = 0; v < nv; ++v)
    if (!on_boundary[v]) trip.emplace_back(index[v], index[v], diag[v]);
  Eigen::SparseMatrix<double> A(ni, ni);
  A.setFromTriplets(trip.begin(), trip.end());
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
  lu.compute(A);
  if (lu.info() != Eigen::Success) return internalError("tutte embedding: factorization failed");
  Eigen::MatrixXd const x = lu.solve(rhs);
  if (lu.info() != Eigen::Success || !x.allFinite())
    return internalError("tutte embedding: solve failed");
  for (int v = 0; v < nv; ++v)
    if (!on_boundary[v]) uv.row(v) = x.row(index[v]);
  return uv;
}

namespace {

// The bounding box of boundary edge k (from b[k] to b[k+1]), for sweeps over x.
struct BoundarySeg {
  double x0, x1, y0, y1;
  int k;
};

// The boundary edges' boxes sorted by x0 (ties: by edge index).
std::vector<BoundarySeg> boundarySegments(MatrixX2d const& uv, std::vector<int> const& b) {
  int const nb = static_cast<int>(b.size());
  std::vector<BoundarySeg> seg(nb);
  for (int k = 0; k < nb; ++k) {
    int const a = b[k], c = b[(k + 1) % nb];
    seg[k] = {std::min(uv(a, 0), uv(c, 0)), std::max(uv(a, 0), uv(c, 0)),
              std::min(uv(a, 1), uv(c, 1)), std::max(uv(a, 1), uv(c, 1)), k};
  }
  std::sort(seg.begin(), seg.end(), [](BoundarySeg const& s, BoundarySeg const& t) {
    return s.x0 < t.x0 || (s.x0 == t.x0 && s.k < t.k);
  });
  return seg;
}

}  // namespace

int countBoundaryIntersections(MatrixX2d const& uv, std::vector<int> const& b, int max_count) {
  int const nb = static_cast<int>(b.size());
  if (nb < 3) return 0;
  std::vector<BoundarySeg> seg = boundarySegments(uv, b);
  int count = 0;
  // Adjacent edges: fold-back (collinear and pointing the same way from the shared vertex).
  for (int k = 0; k < nb; ++k) {
    int const c = b[k], a = b[(k + nb - 1) % nb], d = b[(k + 1) % nb];
    double const o = orient(uv(c, 0), uv(c, 1), uv(a, 0), uv(a, 1), uv(d, 0), uv(d, 1));
    double const dot = (uv(a, 0) - uv(c, 0)) * (uv(d, 0) - uv(c, 0)) +
                       (uv(a, 1) - uv(c, 1)) * (uv(d, 1) - uv(c, 1));
    if (o == 0 && dot > 0 && ++count >= max_count) return count;
  }
  for (int i = 0; i < nb; ++i) {
    BoundarySeg const& s = seg[i];
    for (int j = i + 1; j < nb && seg[j].x0 <= s.x1; ++j) {
      BoundarySeg const& t = seg[j];
      int const dk = std::abs(s.k - t.k);
      if (dk == 1 || dk == nb - 1) continue;  // adjacent: handled above
      if (t.y0 > s.y1 || s.y0 > t.y1) continue;
      int const p1 = b[s.k], p2 = b[(s.k + 1) % nb], p3 = b[t.k], p4 = b[(t.k + 1) % nb];
      double const o1 = orient(uv(p1, 0), uv(p1, 1), uv(p2, 0), uv(p2, 1), uv(p3, 0), uv(p3, 1));
      double const o2 = orient(uv(p1, 0), uv(p1, 1), uv(p2, 0), uv(p2, 1), uv(p4, 0), uv(p4, 1));
      double const o3 = orient(uv(p3, 0), uv(p3, 1), uv(p4, 0), uv(p4, 1), uv(p1, 0), uv(p1, 1));
      double const o4 = orient(uv(p3, 0), uv(p3, 1), uv(p4, 0), uv(p4, 1), uv(p2, 0), uv(p2, 1));
      bool hit;
      if (o1 == 0 && o2 == 0) {
        hit = true;  // collinear with overlapping bounding boxes
      } else {
        hit = ((o1 <= 0 && o2 >= 0) || (o1 >= 0 && o2 <= 0)) &&
              ((o3 <= 0 && o4 >= 0) || (o3 >= 0 && o4 <= 0));
      }
      if (hit && ++count >= max_count) return count;
    }
  }
  return count;
}

namespace {

// Distance between the segments [p0, p1] and [q0, q1] (any dimension): the closest points of the two
// lines clamped to the segments (Ericson, "Real-Time Collision Detection", §5.1.9).
template <typename Vec>
double segmentDistance(Vec const& p0, Vec const& p1, Vec const& q0, Vec const& q1) {
  Vec const d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  double const a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double sv = 0, tv = 0;
  if (a <= 0 && e <= 0) return r.norm();
  if (a <= 0) {
    tv = std::clamp(f / e, 0.0, 1.0);
  } else {
    double const c = d1.dot(r);
    if (e <= 0) {
      sv = std::clamp(-c / a, 0.0, 1.0);
    } else {
      double const b = d1.dot(d2), denom = a * e - b * b;
      sv = denom > 0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      tv = (b * sv + f) / e;
      if (tv < 0) {
        tv = 0;
        sv = std::clamp(-c / a, 0.0, 1.0);
      } else if (tv > 1) {
        tv = 1;
        sv = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + sv * d1) - (q0 + tv * d2)).norm();
}

}  // namespace

ClearanceFrame clearanceFrame(MatrixX3i const& F, MatrixX3d const& V, MatrixX2d const& uv) {
  double area3 = 0, area_uv = 0;
  for (int f = 0; f < F.rows(); ++f) {
    Eigen::Vector3d const p0 = V.row(F(f, 0)).transpose();
    area3 += 0.5 * (V.row(F(f, 1)).transpose() - p0).cross(V.row(F(f, 2)).transpose() - p0).norm();
    area_uv += 0.5 * orient(uv(F(f, 0), 0), uv(F(f, 0), 1), uv(F(f, 1), 0), uv(F(f, 1), 1),
                            uv(F(f, 2), 0), uv(F(f, 2), 1));
  }
  ClearanceFrame fr;
  fr.area3d = area3;
  fr.scale = area_uv > 0 && area3 > 0 ? std::sqrt(area3 / area_uv) : 0.0;
  return fr;
}

double boundaryClearance(MatrixX3i const& F, MatrixX3d const& V, MatrixX2d const& uv,
                         std::vector<int> const& b, double fraction, std::vector<int>* below,
                         double floor, ClearanceFrame const* frame) {
  if (below) below->clear();
  // A pair counts only where the texture puts the two edges this many times closer than the surface
  // does (measured with their own scale).
  constexpr double kClearanceFactor = 4;
  int const nb = static_cast<int>(b.size());
  if (!(fraction > 0) || nb < 4) return 1.0;
  ClearanceFrame const fr = frame ? *frame : clearanceFrame(F, V, uv);
  if (!(fr.scale > 0) || !(fr.area3d > 0)) return 1.0;
  double const scale = fr.scale;
  double const want = fraction * std::sqrt(fr.area3d);  // 3-D units
  double const reach = want / scale;                  // UV distance below which a pair can count
  std::vector<BoundarySeg> seg = boundarySegments(uv, b);
  double worst = 1.0;
  for (int i = 0; i < nb; ++i) {
    BoundarySeg const& s = seg[i];
    for (int j = i + 1; j < nb && seg[j].x0 <= s.x1 + reach; ++j) {
      BoundarySeg const& t = seg[j];
      int const dk = std::abs(s.k - t.k);
      if (dk <= 1 || dk == nb - 1) continue;  // the same or adjacent edges (a shared vertex)
      if (t.y0 > s.y1 + reach || s.y0 > t.y1 + reach) continue;
      int const p1 = b[s.k], p2 = b[(s.k + 1) % nb], p3 = b[t.k], p4 = b[(t.k + 1) % nb];
      double const duv = segmentDistance<Eigen::Vector2d>(uv.row(p1).transpose(), uv.row(p2).transpose(),
                                                          uv.row(p3).transpose(), uv.row(p4).transpose());
      if (duv >= reach) continue;
      double const d3 = segmentDistance<Eigen::Vector3d>(V.row(p1).transpose(), V.row(p2).transpose(),
                                                         V.row(p3).transpose(), V.row(p4).transpose());
      // The two edges' own UV-to-3-D scale: a region the map compresses (fewer texels where the
      // signal is flat) brings nearby boundary edges together in UV as much as the rest of it.
      double const len_uv = (uv.row(p2) - uv.row(p1)).norm() + (uv.row(p4) - uv.row(p3)).norm();
      double const len_3d = (V.row(p2) - V.row(p1)).norm() + (V.row(p4) - V.row(p3)).norm();
      if (!(len_uv > 0) || !(d3 > 0)) continue;
      double const local = len_3d / len_uv;
      double const r = std::max(duv * scale / want, kClearanceFactor * duv * local / d3);
      worst = std::min(worst, r);
      if (below && r < floor) below->insert(below->end(), {p1, p2, p3, p4});
    }
  }
  return worst;
}

EmbeddingCheck checkEmbedding(MatrixX3i const& F, MatrixX2d const& uv, std::vector<int> const& boundary,
                              double min_relative_area) {
  EmbeddingCheck check;
  int const nf = static_cast<int>(F.rows());
  std::vector<double> det(nf);
  double sum = 0;
  for (int f = 0; f < nf; ++f) {
    int const v0 = F(f, 0), v1 = F(f, 1), v2 = F(f, 2);
    det[f] = orient(uv(v0, 0), uv(v0, 1), uv(v1, 0), uv(v1, 1), uv(v2, 0), uv(v2, 1));
    sum += std::abs(det[f]);
  }
  double const threshold = nf > 0 ? min_relative_area * sum / nf : 0;
  for (int f = 0; f < nf; ++f)
    if (!(det[f] > threshold) || !std::isfinite(det[f])) ++check.non_positive_faces;
  if (!uv.allFinite()) check.non_positive_faces = std::max(check.non_positive_faces, 1);
  check.boundary_intersections =
      check.non_positive_faces > 0 ? 0 : countBoundaryIntersections(uv, boundary);
  check.valid = check.non_positive_faces == 0 && check.boundary_intersections == 0;
  return check;
}

}  // namespace sigparam
