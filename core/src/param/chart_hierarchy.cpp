// Multiresolution hierarchy of one chart: half-edge collapses in texture space (Hoppe 1996),
// tensors redistributed fine to coarse in texture space (Sander et al. 2002), positions prolonged
// coarse to fine. See chart_hierarchy.h.
#include "sigparam/param/chart_hierarchy.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>
#include <tuple>

#include "sigparam/mesh/topology.h"
#include "sigparam/metric/affine_rule.h"
#include "sigparam/param/embedding.h"

namespace sigparam {
namespace {

using Vec2 = Eigen::Vector2d;

double cross(Vec2 const& a, Vec2 const& b) { return a.x() * b.y() - a.y() * b.x(); }

// 4√3·area / Σ edge² (1 for an equilateral triangle, 0 when degenerate); negative when clockwise.
double quality(Vec2 const& a, Vec2 const& b, Vec2 const& c) {
  double const area2 = cross(b - a, c - a);
  double const l = (b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm();
  if (!(l > 0)) return 0;
  return 2 * std::sqrt(3.0) * area2 / l;
}

Vec2 uvOf(MatrixX2d const& uv, int v) { return Vec2(uv(v, 0), uv(v, 1)); }

// The progressive mesh under construction.
class Collapser {
 public:
  // boundary: F's boundary loop (checkDiskTopology).
  Collapser(MatrixX3i const& F, MatrixX2d const& uv, std::vector<int> const& boundary,
            HierarchyOptions const& o)
      : F_(F),
        uv_(uv),
        o_(o),
        nv_(static_cast<int>(uv.rows())),
        face_alive_(F.rows(), 1),
        vertex_alive_(nv_, 1),
        vf_(nv_),
        rejected_(nv_),
        boundary_(nv_, 0),
        bn_(nv_, {-1, -1}) {
    for (int f = 0; f < F_.rows(); ++f)
      for (int k = 0; k < 3; ++k) vf_[F_(f, k)].push_back(f);
    // The boundary loop (checkDiskTopology's) gives each boundary vertex its two neighbours on it.
    int const nb = static_cast<int>(boundary.size());
    for (int i = 0; i < nb; ++i) {
      int const v = boundary[i];
      boundary_[v] = 1;
      bn_[v] = {boundary[(i + nb - 1) % nb], boundary[(i + 1) % nb]};
    }
    boundary_vertices_ = boundary;
    std::sort(boundary_vertices_.begin(), boundary_vertices_.end());
    boundary_count_ = nb;
    alive_ = nv_;
    for (int f = 0; f < F_.rows(); ++f)
      for (int k = 0; k < 3; ++k) {
        push(F_(f, k), F_(f, (k + 1) % 3));
        push(F_(f, (k + 1) % 3), F_(f, k));
      }
  }

  int alive() const { return alive_; }

  // Collapses the cheapest valid half-edges until `target` vertices remain or none is valid; false
  // when keep_going said stop.
  bool collapseTo(int target, std::function<bool()> const& keep_going) {
    int count = 0;
    while (alive_ > target && !queue_.empty()) {
      if (keep_going && count++ % 4096 == 0 && !keep_going()) return false;
      auto const [cost, u, w] = queue_.top();
      queue_.pop();
      (void)cost;
      if (!vertex_alive_[u] || !vertex_alive_[w]) continue;
      if (!valid(u, w)) {
        rejected_[u].push_back(w);  // tried again when u's neighbourhood changes
        continue;
      }
      collapse(u, w);
    }
    return true;
  }

  ChartLevel snapshot() const {
    ChartLevel level;
    std::vector<int> index(nv_, -1);
    for (int v = 0; v < nv_; ++v)
      if (vertex_alive_[v]) {
        index[v] = static_cast<int>(level.vertex.size());
        level.vertex.push_back(v);
      }
    int nf = 0;
    for (int f = 0; f < F_.rows(); ++f) nf += face_alive_[f];
    level.F.resize(nf, 3);
    int row = 0;
    for (int f = 0; f < F_.rows(); ++f)
      if (face_alive_[f]) {
        for (int k = 0; k < 3; ++k) level.F(row, k) = index[F_(f, k)];
        ++row;
      }
    return level;
  }

 private:
  using Entry = std::tuple<double, int, int>;

  void push(int u, int w) { queue_.emplace((uvOf(uv_, u) - uvOf(uv_, w)).squaredNorm(), u, w); }

  void neighbours(int v, std::vector<int>* out) const {
    out->clear();
    for (int f : vf_[v])
      for (int k = 0; k < 3; ++k)
        if (F_(f, k) != v) out->push_back(F_(f, k));
    std::sort(out->begin(), out->end());
    out->erase(std::unique(out->begin(), out->end()), out->end());
  }

  // The other end of u's boundary edge that is not w (-1 if none).
  int otherBoundaryNeighbour(int u, int w) const {
    if (bn_[u][0] == w) return bn_[u][1];
    if (bn_[u][1] == w) return bn_[u][0];
    return -1;
  }

  // Whether the segment a–b crosses or touches a boundary edge that has neither a, b nor skip as an
  // end: the new boundary edge of a collapse on the outline must not make the boundary overlap.
  bool crossesBoundary(int a, int b, int skip) const {
    Vec2 const pa = uvOf(uv_, a), pb = uvOf(uv_, b);
    Vec2 const lo = pa.cwiseMin(pb), hi = pa.cwiseMax(pb);
    for (int v : boundary_vertices_) {
      if (!vertex_alive_[v] || v == a || v == b || v == skip) continue;
      for (int n : bn_[v]) {
        if (n < v || n == a || n == b || n == skip) continue;
        Vec2 const pc = uvOf(uv_, v), pd = uvOf(uv_, n);
        if (std::max(pc.x(), pd.x()) < lo.x() || std::min(pc.x(), pd.x()) > hi.x() ||
            std::max(pc.y(), pd.y()) < lo.y() || std::min(pc.y(), pd.y()) > hi.y())
          continue;
        double const o1 = cross(pb - pa, pc - pa), o2 = cross(pb - pa, pd - pa);
        double const o3 = cross(pd - pc, pa - pc), o4 = cross(pd - pc, pb - pc);
        if (o1 * o2 <= 0 && o3 * o4 <= 0) return true;
      }
    }
    return false;
  }

  bool valid(int u, int w) const {
    std::vector<int> opposite;
    for (int f : vf_[u]) {
      int const* r = &F_(f, 0);
      if (r[0] != w && r[1] != w && r[2] != w) continue;
      for (int k = 0; k < 3; ++k)
        if (r[k] != u && r[k] != w) opposite.push_back(r[k]);
    }
    int const shared = static_cast<int>(opposite.size());
    if (shared == 0) return false;  // not adjacent (any more)
    if (boundary_[u]) {
      // Along the boundary only, and never below a triangle's worth of boundary.
      if (shared != 1 || !boundary_[w] || boundary_count_ <= 4) return false;
      int const x = otherBoundaryNeighbour(u, w);
      if (x < 0) return false;
      Vec2 const a = uvOf(uv_, x), b = uvOf(uv_, w), p = uvOf(uv_, u);
      double const len = (b - a).norm();
      if (!(len > 0)) return false;
      double const t = std::clamp((p - a).dot(b - a) / (len * len), 0.0, 1.0);
      if ((p - (a + t * (b - a))).norm() > o_.boundary_flatness * len) return false;
      if (crossesBoundary(x, w, u)) return false;
    } else if (shared != 2) {
      return false;
    }
    // Link condition: the common neighbours of u and w are exactly the opposite vertices.
    std::vector<int> nu, nw, common;
    neighbours(u, &nu);
    neighbours(w, &nw);
    std::set_intersection(nu.begin(), nu.end(), nw.begin(), nw.end(), std::back_inserter(common));
    std::sort(opposite.begin(), opposite.end());
    if (common != opposite) return false;
    // Every remaining face of u stays counter-clockwise and not much thinner.
    Vec2 const pw = uvOf(uv_, w);
    for (int f : vf_[u]) {
      int const* r = &F_(f, 0);
      if (r[0] == w || r[1] == w || r[2] == w) continue;
      Vec2 p[3], q[3];
      for (int k = 0; k < 3; ++k) {
        p[k] = uvOf(uv_, r[k]);
        q[k] = r[k] == u ? pw : p[k];
      }
      double const before = quality(p[0], p[1], p[2]);
      double const after = quality(q[0], q[1], q[2]);
      if (!(after > 0) || after < std::min(o_.min_quality, before)) return false;
    }
    return true;
  }

  void collapse(int u, int w) {
    for (int f : vf_[u]) {
      int* r = &F_(f, 0);
      bool const has_w = r[0] == w || r[1] == w || r[2] == w;
      if (has_w) {
        face_alive_[f] = 0;
        for (int k = 0; k < 3; ++k)
          if (r[k] != u) {
            auto& list = vf_[r[k]];
            list.erase(std::remove(list.begin(), list.end(), f), list.end());
          }
      } else {
        for (int k = 0; k < 3; ++k)
          if (r[k] == u) r[k] = w;
        vf_[w].push_back(f);
      }
    }
    std::sort(vf_[w].begin(), vf_[w].end());
    vf_[u].clear();
    vertex_alive_[u] = 0;
    --alive_;
    if (boundary_[u]) {  // the outline x–u–w becomes x–w
      --boundary_count_;
      int const x = otherBoundaryNeighbour(u, w);
      for (int& n : bn_[x])
        if (n == u) n = w;
      for (int& n : bn_[w])
        if (n == u) n = x;
    }
    // u's former neighbours are now w's, and the half-edges from w and its neighbours that were
    // rejected get another chance: their faces changed.
    std::vector<int> n;
    neighbours(w, &n);
    n.push_back(w);
    for (int a : n) {
      if (a != w) {
        push(a, w);
        push(w, a);
      }
      for (int b : rejected_[a])
        if (vertex_alive_[b]) push(a, b);
      rejected_[a].clear();
    }
    rejected_[u].clear();
  }

  MatrixX3i F_;
  MatrixX2d const& uv_;
  HierarchyOptions o_;
  int nv_;
  std::vector<char> face_alive_, vertex_alive_;
  std::vector<std::vector<int>> vf_, rejected_;
  std::vector<char> boundary_;
  std::vector<std::array<int, 2>> bn_;  // a boundary vertex's two boundary neighbours
  std::vector<int> boundary_vertices_;  // every vertex that was on the boundary
  int boundary_count_ = 0;
  int alive_ = 0;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue_;
};

// Point location among a level's texture triangles (uniform grid of face bounding boxes).
class Locator {
 public:
  Locator(MatrixX3i const& F, MatrixX2d const& p) : F_(F), p_(p) {
    int const nf = static_cast<int>(F.rows());
    lo_ = Vec2(std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
    Vec2 hi = -lo_;
    for (int v = 0; v < p.rows(); ++v) {
      lo_ = lo_.cwiseMin(uvOf(p, v));
      hi = hi.cwiseMax(uvOf(p, v));
    }
    Vec2 const ext = (hi - lo_).cwiseMax(1e-300);
    double const cells = std::max(1.0, static_cast<double>(nf));
    // About one cell per face, and no more than 3·#F + 1 cells however thin the extent.
    double const h =
        std::max(std::sqrt(ext.x() * ext.y() / cells), std::max(ext.x(), ext.y()) / (cells + 1));
    nx_ = std::clamp(static_cast<int>(std::ceil(ext.x() / std::max(h, 1e-300))), 1, 4096);
    ny_ = std::clamp(static_cast<int>(std::ceil(ext.y() / std::max(h, 1e-300))), 1, 4096);
    cx_ = nx_ / ext.x();
    cy_ = ny_ / ext.y();
    start_.assign(static_cast<size_t>(nx_) * ny_ + 1, 0);
    auto forCells = [&](int f, auto&& fn) {
      Vec2 a = uvOf(p_, F(f, 0)), b = a;
      for (int k = 1; k < 3; ++k) {
        a = a.cwiseMin(uvOf(p_, F(f, k)));
        b = b.cwiseMax(uvOf(p_, F(f, k)));
      }
      int const x0 = cellX(a.x()), x1 = cellX(b.x()), y0 = cellY(a.y()), y1 = cellY(b.y());
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) fn(static_cast<size_t>(y) * nx_ + x);
    };
    for (int f = 0; f < nf; ++f) forCells(f, [&](size_t c) { ++start_[c + 1]; });
    for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    items_.resize(start_.back());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (int f = 0; f < nf; ++f) forCells(f, [&](size_t c) { items_[fill[c]++] = f; });
  }

  // The face holding q (the nearest one when none does) and q's barycentric coordinates in it,
  // clamped to the triangle.
  std::pair<int, Eigen::Vector3d> locate(Vec2 const& q) const {
    int const qx = cellX(q.x()), qy = cellY(q.y());
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    Eigen::Vector3d best_b(1, 0, 0);
    int const max_r = std::max(nx_, ny_);
    for (int r = 0; r <= max_r; ++r) {
      for (int y = qy - r; y <= qy + r; ++y) {
        if (y < 0 || y >= ny_) continue;
        for (int x = qx - r; x <= qx + r; ++x) {
          if (x < 0 || x >= nx_) continue;
          if (std::max(std::abs(x - qx), std::abs(y - qy)) != r) continue;  // the ring only
          size_t const c = static_cast<size_t>(y) * nx_ + x;
          for (int i = start_[c]; i < start_[c + 1]; ++i) {
            int const f = items_[i];
            Eigen::Vector3d b;
            double const d = distance(f, q, &b);
            if (d < best_d || (d == best_d && f < best)) {
              best_d = d;
              best = f;
              best_b = b;
            }
          }
        }
      }
      // Anything in a later ring is at least r cell widths away.
      double const ring = r / std::max(cx_, cy_);
      if (best >= 0 && (best_d == 0 || best_d <= ring)) break;
    }
    return {best, best_b};
  }

 private:
  int cellX(double x) const { return cell((x - lo_.x()) * cx_, nx_); }
  int cellY(double y) const { return cell((y - lo_.y()) * cy_, ny_); }
  static int cell(double c, int n) {  // clamped before the conversion (NaN: cell 0)
    return c > 0 ? static_cast<int>(std::min(c, static_cast<double>(n - 1))) : 0;
  }

  // Distance from q to face f (0 inside) and the barycentric coordinates of its nearest point.
  double distance(int f, Vec2 const& q, Eigen::Vector3d* bary) const {
    Vec2 const a = uvOf(p_, F_(f, 0)), b = uvOf(p_, F_(f, 1)), c = uvOf(p_, F_(f, 2));
    double const d = cross(b - a, c - a);
    if (d > 0) {
      double const l1 = cross(q - a, c - a) / d;
      double const l2 = cross(b - a, q - a) / d;
      double const l0 = 1 - l1 - l2;
      if (l0 >= 0 && l1 >= 0 && l2 >= 0) {
        *bary = Eigen::Vector3d(l0, l1, l2);
        return 0;
      }
    }
    double best = std::numeric_limits<double>::infinity();
    Vec2 const v[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
      Vec2 const& s = v[k];
      Vec2 const& e = v[(k + 1) % 3];
      double const len2 = (e - s).squaredNorm();
      double const t = len2 > 0 ? std::clamp((q - s).dot(e - s) / len2, 0.0, 1.0) : 0.0;
      double const dist = (q - (s + t * (e - s))).norm();
      if (dist < best) {
        best = dist;
        Eigen::Vector3d bb = Eigen::Vector3d::Zero();
        bb[k] = 1 - t;
        bb[(k + 1) % 3] = t;
        *bary = bb;
      }
    }
    return best;
  }

  MatrixX3i const& F_;
  MatrixX2d const& p_;
  Vec2 lo_;
  int nx_ = 1, ny_ = 1;
  double cx_ = 1, cy_ = 1;
  std::vector<int> start_, items_;
};

Eigen::Matrix2d edgeMatrix(Vec2 const& a, Vec2 const& b, Vec2 const& c) {
  Eigen::Matrix2d U;
  U.col(0) = b - a;
  U.col(1) = c - a;
  return U;
}

// v's 1-ring in counter-clockwise order (each face (v, a, b) gives the ring edge a -> b): a cycle
// for an interior vertex, else the chain from one boundary neighbour to the other. *closed says
// which.
std::vector<int> orderedRing(MatrixX3i const& F, std::vector<int> const& faces, int v,
                             bool* closed) {
  std::vector<std::pair<int, int>> next;
  std::vector<int> heads, ring;
  for (int f : faces) {
    int const k = F(f, 0) == v ? 0 : F(f, 1) == v ? 1 : 2;
    next.emplace_back(F(f, (k + 1) % 3), F(f, (k + 2) % 3));
    heads.push_back(F(f, (k + 2) % 3));
  }
  if (next.empty()) return ring;
  std::sort(next.begin(), next.end());
  std::sort(heads.begin(), heads.end());
  int first = next.front().first;
  *closed = true;
  for (auto const& e : next)
    if (!std::binary_search(heads.begin(), heads.end(), e.first)) {
      first = e.first;  // nothing leads here: the chain's start
      *closed = false;
    }
  int u = first;
  for (size_t steps = 0; steps <= next.size(); ++steps) {
    ring.push_back(u);
    auto const it = std::lower_bound(next.begin(), next.end(), std::make_pair(u, -1));
    if (it == next.end() || it->first != u) break;
    u = it->second;
    if (u == first) break;
  }
  return ring;
}

// Whether p sees every ring edge counter-clockwise (the triangles of p and the ring are positive).
bool inKernel(std::vector<int> const& ring, bool closed, MatrixX2d const& x, Vec2 const& p) {
  int const m = static_cast<int>(ring.size());
  int const edges = closed ? m : m - 1;
  for (int i = 0; i < edges; ++i) {
    int const a = ring[i], b = ring[(i + 1) % m];
    if (!(cross(uvOf(x, a) - p, uvOf(x, b) - p) > 0)) return false;
  }
  return true;
}

// The centroid of the ring's kernel (the points left of every ring edge) within the ring's bounding
// box, by clipping the box with each edge's half-plane; false when it is empty.
bool kernelCentre(std::vector<int> const& ring, bool closed, MatrixX2d const& x, Vec2* out) {
  int const m = static_cast<int>(ring.size());
  if (m < 2) return false;
  Vec2 lo = uvOf(x, ring[0]), hi = lo;
  for (int v : ring) {
    lo = lo.cwiseMin(uvOf(x, v));
    hi = hi.cwiseMax(uvOf(x, v));
  }
  // Padded by half its diagonal: a ring on one axis-parallel line has a box of no area.
  Vec2 const pad = Vec2::Constant(0.5 * (hi - lo).norm());
  lo -= pad;
  hi += pad;
  std::vector<Vec2> poly = {lo, Vec2(hi.x(), lo.y()), hi, Vec2(lo.x(), hi.y())}, next;
  int const edges = closed ? m : m - 1;
  for (int i = 0; i < edges && !poly.empty(); ++i) {
    Vec2 const a = uvOf(x, ring[i]), d = uvOf(x, ring[(i + 1) % m]) - a;
    next.clear();
    for (size_t j = 0; j < poly.size(); ++j) {
      Vec2 const& s = poly[j];
      Vec2 const& e = poly[(j + 1) % poly.size()];
      double const cs = cross(d, s - a), ce = cross(d, e - a);
      if (cs >= 0) next.push_back(s);
      if ((cs >= 0) != (ce >= 0)) next.push_back(s + (cs / (cs - ce)) * (e - s));
    }
    poly.swap(next);
  }
  if (poly.size() < 3) return false;
  double area = 0;
  Vec2 centre = Vec2::Zero();
  for (size_t j = 0; j < poly.size(); ++j) {
    Vec2 const& s = poly[j];
    Vec2 const& e = poly[(j + 1) % poly.size()];
    double const w = cross(s, e);
    area += w;
    centre += w * (s + e);
  }
  if (!(area > 0)) return false;
  *out = centre / (3 * area);
  return true;
}

}  // namespace

MatrixX2d levelUv(MatrixX2d const& uv, ChartLevel const& level) {
  MatrixX2d out(static_cast<int>(level.vertex.size()), 2);
  for (int i = 0; i < out.rows(); ++i) out.row(i) = uv.row(level.vertex[i]);
  return out;
}

Result<ChartHierarchy> buildChartHierarchy(MatrixX3i const& F, MatrixX2d const& uv,
                                           HierarchyOptions const& options,
                                           std::function<bool()> const& keep_going) {
  ChartHierarchy h;
  ChartLevel fine;
  fine.F = F;
  fine.vertex.resize(uv.rows());
  for (int v = 0; v < uv.rows(); ++v) fine.vertex[v] = v;
  h.levels.push_back(std::move(fine));
  if (!(options.ratio > 1)) return h;
  auto boundary = checkDiskTopology(F, static_cast<int>(uv.rows()));
  if (!boundary) return boundary.status();
  Collapser pm(F, uv, *boundary, options);
  int previous = pm.alive();
  while (true) {
    int const target = static_cast<int>(std::ceil(previous / options.ratio));
    if (target < options.coarsest_vertices) break;
    if (!pm.collapseTo(target, keep_going)) return cancelled("param: cancelled");
    // A level that is not much coarser than the previous one is not worth optimizing on.
    if (pm.alive() * std::sqrt(options.ratio) > previous) break;
    h.levels.push_back(pm.snapshot());
    if (pm.alive() > target) break;  // nothing more could be collapsed
    previous = pm.alive();
  }
  // Where each level's vertices sit in the next coarser level at the UVs.
  for (size_t k = 0; k + 1 < h.levels.size(); ++k) {
    ChartLevel& fine_level = h.levels[k];
    ChartLevel const& coarse = h.levels[k + 1];
    MatrixX2d const p = levelUv(uv, coarse);
    Locator const where(coarse.F, p);
    size_t const n = fine_level.vertex.size();
    fine_level.coarse_vertex.assign(n, -1);
    fine_level.coarse_face.assign(n, -1);
    fine_level.coarse_bary.assign(n, Eigen::Vector3d::Zero());
    size_t j = 0;  // both vertex lists increase
    for (size_t i = 0; i < n; ++i) {
      int const v = fine_level.vertex[i];
      while (j < coarse.vertex.size() && coarse.vertex[j] < v) ++j;
      if (j < coarse.vertex.size() && coarse.vertex[j] == v) {
        fine_level.coarse_vertex[i] = static_cast<int>(j);
        continue;
      }
      auto const [f, b] = where.locate(uvOf(uv, v));
      fine_level.coarse_face[i] = f;
      fine_level.coarse_bary[i] = b;
    }
  }
  return h;
}

ChartProblem restrictProblem(ChartProblem const& fine, MatrixX2d const& uv,
                             ChartLevel const& coarse) {
  int const ncf = static_cast<int>(coarse.F.rows());
  MatrixX2d const p = levelUv(uv, coarse);
  Locator const where(coarse.F, p);
  bool const has_h = !fine.htilde.empty(), has_m = !fine.imt.empty();
  std::vector<Eigen::Matrix2d> S(ncf, Eigen::Matrix2d::Zero()), M(ncf, Eigen::Matrix2d::Zero());
  std::vector<Eigen::Matrix3d> H(ncf, Eigen::Matrix3d::Zero());
  std::vector<char> hit(ncf, 0);
  Eigen::Matrix2d total_s = Eigen::Matrix2d::Zero();
  double total_uv_area = 0;
  for (int f = 0; f < fine.F.rows(); ++f) {
    Vec2 const a = uvOf(uv, fine.F(f, 0)), b = uvOf(uv, fine.F(f, 1)), c = uvOf(uv, fine.F(f, 2));
    Eigen::Matrix2d const J = textureToCanonical(fine.X[f], edgeMatrix(a, b, c));
    int const cf = where.locate((a + b + c) / 3).first;
    Eigen::Matrix2d const s = fine.area[f] * J.transpose() * J;
    S[cf] += s;
    total_s += s;
    total_uv_area += 0.5 * cross(b - a, c - a);
    if (has_h) H[cf] += transformHtilde(fine.htilde[f], J);
    if (has_m) M[cf] += transformImt(fine.imt[f], J);
    hit[cf] = 1;
  }
  // A coarse face that holds no fine centroid (a thin one) takes half the stretch tensor of its
  // neighbour with the most, so that every face has one and the total stays the same; one with no
  // such neighbour gets the chart's mean density below, which adds to the total.
  if (std::find(hit.begin(), hit.end(), 0) != hit.end()) {
    Mesh level_mesh;  // the coarse faces on their own vertices, each vertex its own weld class
    level_mesh.F = coarse.F;
    level_mesh.V = MatrixX3d::Zero(static_cast<int>(coarse.vertex.size()), 3);
    std::vector<int> own(coarse.vertex.size());
    std::iota(own.begin(), own.end(), 0);
    FaceAdjacency const adjacency = faceAdjacency(level_mesh, own);
    for (int f = 0; f < ncf; ++f) {
      if (hit[f]) continue;
      int from = -1;
      for (int g : adjacency.neighbour[f])
        if (g >= 0 && hit[g] && (from < 0 || S[g].trace() > S[from].trace())) from = g;
      if (from < 0) continue;  // the chart's mean density below
      S[f] = S[from] = 0.5 * S[from];
      hit[f] = 1;
    }
  }
  ChartProblem out;
  out.F = coarse.F;
  out.V.resize(static_cast<int>(coarse.vertex.size()), 3);
  for (size_t i = 0; i < coarse.vertex.size(); ++i)
    out.V.row(static_cast<int>(i)) = fine.V.row(coarse.vertex[i]);
  out.X.resize(ncf);
  out.area.resize(ncf);
  if (has_h) out.htilde.resize(ncf);
  if (has_m) out.imt.resize(ncf);
  for (int f = 0; f < ncf; ++f) {
    Eigen::Matrix2d const U =
        edgeMatrix(uvOf(p, coarse.F(f, 0)), uvOf(p, coarse.F(f, 1)), uvOf(p, coarse.F(f, 2)));
    Eigen::Matrix2d St = S[f];
    if (!hit[f])
      St = total_s * (0.5 * U.determinant() / total_uv_area);  // the chart's mean density
    Eigen::Matrix2d Sl = U.transpose() * St * U;
    Sl = 0.5 * (Sl + Sl.transpose()).eval();
    double const area = std::pow(std::max(Sl.determinant(), 0.0) / 4, 0.25);
    Eigen::Matrix2d X;
    Eigen::LLT<Eigen::Matrix2d> llt(Sl / area);
    if (area > 0 && std::isfinite(area) && llt.info() == Eigen::Success) {
      X = llt.matrixU();
    } else {  // no usable stretch tensor: the texture triangle itself as the frame
      X = U;
    }
    out.X[f] = X;
    out.area[f] = 0.5 * X.determinant();
    Eigen::Matrix2d const Jinv = U * X.inverse();  // canonical -> texture
    if (has_h) out.htilde[f] = transformHtilde(H[f], Jinv);
    if (has_m) out.imt[f] = transformImt(M[f], Jinv);
  }
  return out;
}

MatrixX2d prolongate(ChartHierarchy const& h, int k, MatrixX2d const& coarse_uv) {
  ChartLevel const& coarse = h.levels[k];
  ChartLevel const& fine = h.levels[k - 1];
  int const n = static_cast<int>(fine.vertex.size());
  MatrixX2d x(n, 2);
  for (int i = 0; i < n; ++i) {
    if (fine.coarse_vertex[i] >= 0) {
      x.row(i) = coarse_uv.row(fine.coarse_vertex[i]);
      continue;
    }
    int const f = fine.coarse_face[i];
    Eigen::Vector3d const& b = fine.coarse_bary[i];
    x.row(i) = b[0] * coarse_uv.row(coarse.F(f, 0)) + b[1] * coarse_uv.row(coarse.F(f, 1)) +
               b[2] * coarse_uv.row(coarse.F(f, 2));
  }
  // A fine triangle across a coarse edge where the coarse map bends can flip: its vertices move to
  // the centre of their ring's kernel. Moving a vertex changes only its own triangles, so each move
  // that finds a kernel leaves fewer flipped triangles.
  int const nf = static_cast<int>(fine.F.rows());
  auto flipped = [&](int f) {
    return !(cross(uvOf(x, fine.F(f, 1)) - uvOf(x, fine.F(f, 0)),
                   uvOf(x, fine.F(f, 2)) - uvOf(x, fine.F(f, 0))) > 0);
  };
  std::vector<int> bad;
  for (int f = 0; f < nf; ++f)
    if (flipped(f)) bad.push_back(f);
  if (bad.empty()) return x;
  std::vector<std::vector<int>> faces(n);
  for (int f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c) faces[fine.F(f, c)].push_back(f);
  for (int pass = 0; pass < 8 && !bad.empty(); ++pass) {
    std::vector<int> verts;
    for (int f : bad)
      for (int c = 0; c < 3; ++c) verts.push_back(fine.F(f, c));
    std::sort(verts.begin(), verts.end());
    verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
    for (int v : verts) {
      bool closed = true;
      std::vector<int> const ring = orderedRing(fine.F, faces[v], v, &closed);
      if (inKernel(ring, closed, x, uvOf(x, v))) continue;
      Vec2 q;
      if (kernelCentre(ring, closed, x, &q) && inKernel(ring, closed, x, q))
        x.row(v) = q.transpose();
    }
    bad.clear();
    for (int f = 0; f < nf; ++f)
      if (flipped(f)) bad.push_back(f);
  }
  return x;
}

}  // namespace sigparam
