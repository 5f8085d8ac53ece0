#include "triangle_bvh.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>
#include <numeric>

#include "sigparam/util/parallel.h"

namespace sigparam::detail {
namespace {

constexpr int kBins = 16;
constexpr int kMaxLeaf = 4;
constexpr int kMaxDepth = 60;      // beyond it, object-median splits bound the depth
constexpr int kStackSize = 160;    // > kMaxDepth + log2(2^31)
constexpr double kBaryEps = 1e-12; // tolerance of the edge tests (closes cracks between triangles)
// From this many triangles on, the subtrees below depth kDeferDepth (up to 2^kDeferDepth) are built
// at once (parallelFor).
constexpr int kParallelBuildItems = 16384;
constexpr int kDeferDepth = 3;

struct Box {
  double lo[3] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                  std::numeric_limits<double>::infinity()};
  double hi[3] = {-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                  -std::numeric_limits<double>::infinity()};
  void grow(double const* p) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  }
  void grow(Box const& b) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], b.lo[k]);
      hi[k] = std::max(hi[k], b.hi[k]);
    }
  }
  bool empty() const { return lo[0] > hi[0]; }
  double halfArea() const {
    if (empty()) return 0;
    double const x = hi[0] - lo[0], y = hi[1] - lo[1], z = hi[2] - lo[2];
    return x * y + y * z + z * x;
  }
};

struct BuildItem {
  Box box;
  double c[3];  // centroid of the box
  int tri;      // its face
};

// A subtree left for later: node `node` over items [begin, end) at `depth`.
struct Deferred {
  int node, begin, end, depth;
};

struct Builder {
  std::vector<BuildItem> items;
  double pad = 0;
  // When set, nodes at defer_depth are not built but recorded (in the order met), to be built as
  // subtrees of their own (TriangleBvh::build).
  std::vector<Deferred>* deferred = nullptr;
  int defer_depth = 0;

  template <typename NodeVec>
  void build(NodeVec& nodes, int node, int begin, int end, int depth) {
    if (deferred != nullptr && depth == defer_depth) {
      deferred->push_back({node, begin, end, depth});
      return;
    }
    Box box, cbox;
    for (int i = begin; i < end; ++i) {
      box.grow(items[i].box);
      cbox.grow(items[i].c);
    }
    for (int k = 0; k < 3; ++k) {
      nodes[node].lo[k] = box.lo[k] - pad;
      nodes[node].hi[k] = box.hi[k] + pad;
    }
    int const n = end - begin;
    auto makeLeaf = [&] {
      nodes[node].first = begin;
      nodes[node].count = n;
    };
    if (n <= 2) return makeLeaf();
    int axis = 0;
    for (int k = 1; k < 3; ++k)
      if (cbox.hi[k] - cbox.lo[k] > cbox.hi[axis] - cbox.lo[axis]) axis = k;
    double const extent = cbox.hi[axis] - cbox.lo[axis];
    int mid = -1;
    if (extent > 0 && depth < kMaxDepth) {
      std::array<Box, kBins> bin_box;
      std::array<int, kBins> bin_count{};
      double const scale = kBins / extent;
      auto binOf = [&](BuildItem const& it) {
        int b = static_cast<int>((it.c[axis] - cbox.lo[axis]) * scale);
        return std::clamp(b, 0, kBins - 1);
      };
      for (int i = begin; i < end; ++i) {
        int const b = binOf(items[i]);
        bin_box[b].grow(items[i].box);
        ++bin_count[b];
      }
      // Sweep: cost of splitting after bin s = A_left·N_left + A_right·N_right.
      std::array<double, kBins> right_area{};
      std::array<int, kBins> right_count{};
      Box acc;
      int cnt = 0;
      for (int s = kBins - 1; s > 0; --s) {
        acc.grow(bin_box[s]);
        cnt += bin_count[s];
        right_area[s] = acc.halfArea();
        right_count[s] = cnt;
      }
      Box left;
      int lcnt = 0;
      double best_cost = std::numeric_limits<double>::infinity();
      int best_split = -1;
      for (int s = 0; s < kBins - 1; ++s) {
        left.grow(bin_box[s]);
        lcnt += bin_count[s];
        if (lcnt == 0 || right_count[s + 1] == 0) continue;
        double const cost = left.halfArea() * lcnt + right_area[s + 1] * right_count[s + 1];
        if (cost < best_cost) {
          best_cost = cost;
          best_split = s;
        }
      }
      double const leaf_cost = box.halfArea() * n;
      if (best_split >= 0) {
        if (n <= kMaxLeaf && best_cost >= leaf_cost) return makeLeaf();
        auto it = std::partition(items.begin() + begin, items.begin() + end,
                                 [&](BuildItem const& x) { return binOf(x) <= best_split; });
        mid = static_cast<int>(it - items.begin());
      }
    }
    if (mid <= begin || mid >= end) {
      if (n <= kMaxLeaf) return makeLeaf();
      // Object median along the axis (ties by triangle index: deterministic).
      mid = begin + n / 2;
      std::nth_element(items.begin() + begin, items.begin() + mid, items.begin() + end,
                       [&](BuildItem const& a, BuildItem const& b) {
                         return a.c[axis] != b.c[axis] ? a.c[axis] < b.c[axis] : a.tri < b.tri;
                       });
    }
    int const left_child = static_cast<int>(nodes.size());
    nodes.emplace_back();
    nodes.emplace_back();
    nodes[node].first = left_child;
    nodes[node].count = 0;
    build(nodes, left_child, begin, mid, depth + 1);
    build(nodes, left_child + 1, mid, end, depth + 1);
  }
};

inline double dot3(double const* a, double const* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline void cross3(double const* a, double const* b, double* o) {
  o[0] = a[1] * b[2] - a[2] * b[1];
  o[1] = a[2] * b[0] - a[0] * b[2];
  o[2] = a[0] * b[1] - a[1] * b[0];
}

// Closest point of triangle (a, a+e1, a+e2) to p (Ericson, Real-Time Collision Detection, §5.1.5),
// as barycentric weights (w0, w1, w2) of the three corners.
inline void closestOnTriangle(double const* a, double const* e1, double const* e2, double const* p,
                              double* w) {
  double const ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  double const d1 = dot3(e1, ap), d2 = dot3(e2, ap);
  if (d1 <= 0 && d2 <= 0) { w[0] = 1; w[1] = 0; w[2] = 0; return; }
  double const bp[3] = {ap[0] - e1[0], ap[1] - e1[1], ap[2] - e1[2]};
  double const d3 = dot3(e1, bp), d4 = dot3(e2, bp);
  if (d3 >= 0 && d4 <= d3) { w[0] = 0; w[1] = 1; w[2] = 0; return; }
  double const vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    double const v = d1 / (d1 - d3);
    w[0] = 1 - v; w[1] = v; w[2] = 0; return;
  }
  double const cp[3] = {ap[0] - e2[0], ap[1] - e2[1], ap[2] - e2[2]};
  double const d5 = dot3(e1, cp), d6 = dot3(e2, cp);
  if (d6 >= 0 && d5 <= d6) { w[0] = 0; w[1] = 0; w[2] = 1; return; }
  double const vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    double const v = d2 / (d2 - d6);
    w[0] = 1 - v; w[1] = 0; w[2] = v; return;
  }
  double const va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    double const v = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    w[0] = 0; w[1] = 1 - v; w[2] = v; return;
  }
  double const denom = 1.0 / (va + vb + vc);
  double const v = vb * denom, u = vc * denom;
  w[0] = 1 - v - u; w[1] = v; w[2] = u;
}

}  // namespace

void TriangleBvh::build(MatrixX3d const& V, MatrixX3i const& F, int threads) {
  tris_.clear();
  nodes_.clear();
  // Face f as a triangle of the queries (corner 0 and the two edges from it).
  auto triangleOf = [&](int f) {
    Eigen::Vector3d const a = V.row(F(f, 0)).transpose();
    Eigen::Vector3d const e1 = V.row(F(f, 1)).transpose() - a;
    Eigen::Vector3d const e2 = V.row(F(f, 2)).transpose() - a;
    Tri t;
    for (int k = 0; k < 3; ++k) {
      t.v0[k] = a[k];
      t.e1[k] = e1[k];
      t.e2[k] = e2[k];
    }
    t.face = f;
    return t;
  };
  Builder b;
  b.items.reserve(static_cast<size_t>(F.rows()));
  Box all;
  for (int f = 0; f < F.rows(); ++f) {
    Tri const t = triangleOf(f);
    Eigen::Map<Eigen::Vector3d const> const a(t.v0), e1(t.e1), e2(t.e2);
    double const area2 = e1.cross(e2).norm();
    if (!(area2 > 0) || !std::isfinite(area2) || !a.allFinite()) continue;  // degenerate: ignored
    BuildItem item;
    for (int i = 0; i < 3; ++i) {
      double const q[3] = {V(F(f, i), 0), V(F(f, i), 1), V(F(f, i), 2)};
      item.box.grow(q);
    }
    for (int k = 0; k < 3; ++k) item.c[k] = 0.5 * (item.box.lo[k] + item.box.hi[k]);
    item.tri = f;
    all.grow(item.box);
    b.items.push_back(item);
  }
  if (b.items.empty()) return;
  double diag = 0;
  for (int k = 0; k < 3; ++k) diag += (all.hi[k] - all.lo[k]) * (all.hi[k] - all.lo[k]);
  double mag = 0;
  for (int k = 0; k < 3; ++k) mag = std::max({mag, std::abs(all.lo[k]), std::abs(all.hi[k])});
  b.pad = 1e-9 * std::sqrt(diag) + 1e-14 * mag;
  nodes_.reserve(2 * b.items.size());
  nodes_.emplace_back();
  int const count = static_cast<int>(b.items.size());
  if (count < kParallelBuildItems) {
    b.build(nodes_, 0, 0, count, 0);
  } else {
    // The top kDeferDepth levels here, then the subtrees below them at once, each into nodes of
    // its own, appended in the order they were met: the same tree as one recursion (each subtree
    // is its items' own recursion), numbered by a rule that does not depend on the threads.
    std::vector<Deferred> deferred;
    b.deferred = &deferred;
    b.defer_depth = kDeferDepth;
    b.build(nodes_, 0, 0, count, 0);
    b.deferred = nullptr;
    std::vector<std::vector<Node>> sub(deferred.size());
    (void)parallelFor(static_cast<int64_t>(deferred.size()), threads, [&](int64_t i) {
      Deferred const& d = deferred[static_cast<size_t>(i)];
      std::vector<Node>& local = sub[static_cast<size_t>(i)];
      local.reserve(2 * static_cast<size_t>(d.end - d.begin));
      local.emplace_back();
      b.build(local, 0, d.begin, d.end, d.depth);  // disjoint item ranges: safe at once
    });
    for (size_t i = 0; i < deferred.size(); ++i) {
      std::vector<Node>& local = sub[i];
      int const offset = static_cast<int>(nodes_.size()) - 1;  // local node k > 0 -> offset + k
      for (Node& n : local)
        if (n.count == 0) n.first += offset;
      nodes_[static_cast<size_t>(deferred[i].node)] = local[0];
      nodes_.insert(nodes_.end(), local.begin() + 1, local.end());
      std::vector<Node>().swap(local);
    }
  }
  // The triangles in the leaves' order, made again from the mesh (no second copy while building).
  tris_.resize(b.items.size());
  for (size_t i = 0; i < b.items.size(); ++i) tris_[i] = triangleOf(b.items[i].tri);
}

bool TriangleBvh::nearestLineHit(Eigen::Vector3d const& pe, Eigen::Vector3d const& de, double t_max,
                                 TriangleHit* hit) const {
  if (nodes_.empty()) return false;
  double const p[3] = {pe[0], pe[1], pe[2]};
  double const d[3] = {de[0], de[1], de[2]};
  double inv[3];
  for (int k = 0; k < 3; ++k) {
    double const dk = std::abs(d[k]) < 1e-300 ? std::copysign(1e-300, d[k]) : d[k];
    inv[k] = 1.0 / dk;
  }
  bool found = false;
  double best_abs = t_max, best_t = 0;
  // Per axis, the side of a box the line enters first (lo for a positive direction): the slab test
  // below without a comparison per axis.
  bool const neg[3] = {inv[0] < 0, inv[1] < 0, inv[2] < 0};
  // Interval of the line inside node n intersected with [-best_abs, best_abs]; returns min |t| or -1.
  auto enter = [&](Node const& n) {
    double t0 = -best_abs, t1 = best_abs;
    for (int k = 0; k < 3; ++k) {
      double const a = ((neg[k] ? n.hi[k] : n.lo[k]) - p[k]) * inv[k];
      double const b = ((neg[k] ? n.lo[k] : n.hi[k]) - p[k]) * inv[k];
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
    }
    if (!(t0 <= t1)) return -1.0;
    return (t0 <= 0 && t1 >= 0) ? 0.0 : std::min(std::abs(t0), std::abs(t1));
  };
  int stack[kStackSize];
  int sp = 0;
  if (enter(nodes_[0]) < 0) return false;
  stack[sp++] = 0;
  while (sp > 0) {
    Node const& n = nodes_[stack[--sp]];
    if (n.count > 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        Tri const& tr = tris_[i];
        double pv[3];
        cross3(d, tr.e2, pv);
        double const det = dot3(tr.e1, pv);
        if (det == 0 || !std::isfinite(det)) continue;
        double const idet = 1.0 / det;
        double const tv[3] = {p[0] - tr.v0[0], p[1] - tr.v0[1], p[2] - tr.v0[2]};
        double const u = dot3(tv, pv) * idet;
        if (u < -kBaryEps || u > 1 + kBaryEps) continue;
        double qv[3];
        cross3(tv, tr.e1, qv);
        double const v = dot3(d, qv) * idet;
        if (v < -kBaryEps || u + v > 1 + kBaryEps) continue;
        double const t = dot3(tr.e2, qv) * idet;
        double const at = std::abs(t);
        bool take;
        if (!found) {
          take = at <= best_abs;
        } else {
          take = at < best_abs || (at == best_abs && t > 0 && best_t < 0);
        }
        if (!take) continue;
        found = true;
        best_abs = at;
        best_t = t;
        double uu = std::max(u, 0.0), vv = std::max(v, 0.0);
        double const s = uu + vv;
        if (s > 1) { uu /= s; vv /= s; }
        hit->face = tr.face;
        hit->b0 = 1 - uu - vv;
        hit->b1 = uu;
        hit->b2 = vv;
        hit->t = t;
      }
      continue;
    }
    int const l = n.first, r = n.first + 1;
    double const dl = enter(nodes_[l]);
    double const dr = enter(nodes_[r]);
    bool const okl = dl >= 0 && (!found || dl <= best_abs);
    bool const okr = dr >= 0 && (!found || dr <= best_abs);
    if (okl && okr) {
      // Push the farther first so the nearer is visited next.
      if (dl <= dr) { stack[sp++] = r; stack[sp++] = l; }
      else { stack[sp++] = l; stack[sp++] = r; }
    } else if (okl) {
      stack[sp++] = l;
    } else if (okr) {
      stack[sp++] = r;
    }
    assert(sp <= kStackSize);
  }
  return found;
}

bool TriangleBvh::closestPoint(Eigen::Vector3d const& pe, TriangleHit* hit) const {
  if (nodes_.empty()) return false;
  double const p[3] = {pe[0], pe[1], pe[2]};
  auto boxDist2 = [&](Node const& n) {
    double s = 0;
    for (int k = 0; k < 3; ++k) {
      double const e = std::max({n.lo[k] - p[k], 0.0, p[k] - n.hi[k]});
      s += e * e;
    }
    return s;
  };
  double best = std::numeric_limits<double>::infinity();
  bool found = false;
  int stack[kStackSize];
  double stack_d[kStackSize];
  int sp = 0;
  stack[sp] = 0;
  stack_d[sp++] = boxDist2(nodes_[0]);
  while (sp > 0) {
    --sp;
    if (stack_d[sp] > best) continue;
    Node const& n = nodes_[stack[sp]];
    if (n.count > 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        Tri const& tr = tris_[i];
        double w[3];
        closestOnTriangle(tr.v0, tr.e1, tr.e2, p, w);
        double q[3], s = 0;
        for (int k = 0; k < 3; ++k) {
          q[k] = tr.v0[k] + w[1] * tr.e1[k] + w[2] * tr.e2[k] - p[k];
          s += q[k] * q[k];
        }
        if (!found || s < best) {
          found = true;
          best = s;
          hit->face = tr.face;
          hit->b0 = w[0];
          hit->b1 = w[1];
          hit->b2 = w[2];
          hit->t = s;
        }
      }
      continue;
    }
    int const l = n.first, r = n.first + 1;
    double const dl = boxDist2(nodes_[l]);
    double const dr = boxDist2(nodes_[r]);
    if (dl <= dr) {
      if (dr <= best) { stack[sp] = r; stack_d[sp++] = dr; }
      if (dl <= best) { stack[sp] = l; stack_d[sp++] = dl; }
    } else {
      if (dl <= best) { stack[sp] = l; stack_d[sp++] = dl; }
      if (dr <= best) { stack[sp] = r; stack_d[sp++] = dr; }
    }
    assert(sp <= kStackSize);
  }
  return found;
}

}  // namespace sigparam::detail
