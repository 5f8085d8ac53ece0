// Per-face tensors H~, IMT (Tewari et al. 2004 §4.4; Sander et al. 2002). See face_tensors.h.
#include "sigparam/metric/face_tensors.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <unordered_map>

#include "sigparam/mesh/topology.h"
#include "sigparam/metric/affine_rule.h"
#include "sigparam/metric/canonical_frame.h"
#include "sigparam/util/parallel.h"

namespace sigparam {
namespace {

constexpr int kMaxFitPoints = 64;

// Lattice point (a, b) of a face subdivided into N segments per edge: barycentric weights
// ((N-a-b)/N, a/N, b/N) of corners 0, 1, 2. Row-major index over b.
inline int latticeIndex(int N, int a, int b) { return LatticeSamples::latticeIndex(N, a, b); }

// ----------------------------------------------------------------------------- quadratic fit
//
// The least-squares quadratic's second derivatives are a linear function of the sample values:
// h = W y with W (3 by k) depending only on the positions. W is computed in centred, whitened
// coordinates z = L^-1 (x - c) (L L^T the positions' covariance), where 1, z1, z2 are orthogonal:
// the quadratic monomials m = [z1^2, z2^2, sqrt2 z1 z2] are projected off span{1, z1, z2} (m~), their
// coefficients are S^-1 m~^T y with S = m~^T m~ (3x3), and h_x = Q(L^-1) D coef with
// D coef = [2a, sqrt2 c', 2b]. Under a rotation of z the monomial vector transforms orthogonally,
// so the conditioning measure det(S) / (tr(S)/3)^3 is invariant to any affine map of the positions.

// Samples whose conditioning measure is below this determine no quadratic (e.g. all on two lines).
constexpr double kMinConditioning = 1e-6;

// Writes W (row-major 3 by k: w[0..k) = h_ss weights, w[k..2k) h_st, w[2k..3k) h_tt). Returns the
// conditioning measure in [0, 1] (0 when degenerate: W is then the minimum-norm operator, or zero
// when the points are collinear). scratch: at least 3k doubles.
double hessianOperator(int k, double const* px, double const* py, double* w, double* scratch) {
  std::fill(w, w + 3 * k, 0.0);
  if (k < 1) return 0.0;
  double cx = 0, cy = 0;
  for (int i = 0; i < k; ++i) {
    cx += px[i];
    cy += py[i];
  }
  cx /= k;
  cy /= k;
  double cxx = 0, cxy = 0, cyy = 0;
  for (int i = 0; i < k; ++i) {
    double const dx = px[i] - cx, dy = py[i] - cy;
    cxx += dx * dx;
    cxy += dx * dy;
    cyy += dy * dy;
  }
  cxx /= k;
  cxy /= k;
  cyy /= k;
  double const l11 = std::sqrt(cxx);
  double const l21 = l11 > 0 ? cxy / l11 : 0.0;
  double const r = cyy - l21 * l21;
  double const l22 = r > 0 ? std::sqrt(r) : 0.0;
  if (!(l11 > 0) || !(l22 > 1e-9 * l11) || !std::isfinite(l11) || !std::isfinite(l22))
    return 0.0;  // collinear: no second derivative across the line can be estimated
  double const i11 = 1.0 / l11, i21 = -l21 / (l11 * l22), i22 = 1.0 / l22;
  // z, and the moments of the monomials against the linear basis: with z centred and whitened,
  // Σ 1 = k, Σ z = 0 and Σ z zᵀ = k I, so the projection of m_j onto span{1, z1, z2} is
  // (Mom(j, ·) / k) · [1 z1 z2]. Mom(j, l) = Σ m_j lin_l, m = [z1², z2², √2 z1 z2]: seven
  // distinct sums.
  double* z1 = scratch;  // reuse scratch rows: z1, z2
  double* z2 = scratch + k;
  double a20 = 0, a02 = 0, a11 = 0, a30 = 0, a21 = 0, a12 = 0, a03 = 0;  // Σ z1^p z2^q
  for (int i = 0; i < k; ++i) {
    double const dx = px[i] - cx, dy = py[i] - cy;
    double const u = i11 * dx, v = i21 * dx + i22 * dy;
    z1[i] = u;
    z2[i] = v;
    double const uu = u * u, vv = v * v, uv = u * v;
    a20 += uu;
    a02 += vv;
    a11 += uv;
    a30 += uu * u;
    a21 += uu * v;
    a12 += uv * v;
    a03 += vv * v;
  }
  double const sqrt2 = std::sqrt(2.0);
  double const ik = 1.0 / k;
  // P(j, l) = Mom(j, l) / k; m~_j = m_j - P(j, 0) - P(j, 1) z1 - P(j, 2) z2.
  double const P[3][3] = {{a20 * ik, a30 * ik, a21 * ik},
                          {a02 * ik, a12 * ik, a03 * ik},
                          {sqrt2 * a11 * ik, sqrt2 * a21 * ik, sqrt2 * a12 * ik}};
  // m~ stored row-major 3 by k in w (temporarily), S = m~ m~^T.
  double s00 = 0, s01 = 0, s02 = 0, s11 = 0, s12 = 0, s22 = 0;
  for (int i = 0; i < k; ++i) {
    double const u = z1[i], v = z2[i];
    double const t0 = u * u - (P[0][0] + P[0][1] * u + P[0][2] * v);
    double const t1 = v * v - (P[1][0] + P[1][1] * u + P[1][2] * v);
    double const t2 = sqrt2 * u * v - (P[2][0] + P[2][1] * u + P[2][2] * v);
    w[i] = t0;
    w[k + i] = t1;
    w[2 * k + i] = t2;
    s00 += t0 * t0;
    s01 += t0 * t1;
    s02 += t0 * t2;
    s11 += t1 * t1;
    s12 += t1 * t2;
    s22 += t2 * t2;
  }
  Eigen::Matrix3d S;
  S << s00, s01, s02, s01, s11, s12, s02, s12, s22;
  double const tr = S.trace();
  double cond = 0.0;
  Eigen::Matrix3d Sinv;
  if (tr > 0 && std::isfinite(tr)) {
    double const t3 = tr / 3.0;
    cond = std::max(0.0, S.determinant() / (t3 * t3 * t3));
  }
  if (cond >= kMinConditioning) {
    Sinv = S.inverse();
  } else {
    // Minimum-norm: pseudo-inverse of S.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
    Eigen::Vector3d ev = es.eigenvalues();
    double const emax = std::max(ev.maxCoeff(), 0.0);
    for (int j = 0; j < 3; ++j) ev[j] = ev[j] > 1e-9 * emax && emax > 0 ? 1.0 / ev[j] : 0.0;
    Sinv = es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
  }
  Eigen::Matrix2d Linv;
  Linv << i11, 0.0, i21, i22;
  Eigen::Matrix3d D;  // coefficients (a, b, c') of [z1^2, z2^2, sqrt2 z1z2] -> [h_ss, h_st, h_tt]
  D << 2, 0, 0, 0, 0, sqrt2, 0, 2, 0;
  Eigen::Matrix3d const M = hessianTransform(Linv) * D * Sinv;
  // W = M m~ (m~ currently in w): column by column.
  double const M00 = M(0, 0), M01 = M(0, 1), M02 = M(0, 2), M10 = M(1, 0), M11 = M(1, 1), M12 = M(1, 2),
               M20 = M(2, 0), M21 = M(2, 1), M22 = M(2, 2);
  for (int i = 0; i < k; ++i) {
    double const t0 = w[i], t1 = w[k + i], t2 = w[2 * k + i];
    w[i] = M00 * t0 + M01 * t1 + M02 * t2;
    w[k + i] = M10 * t0 + M11 * t1 + M12 * t2;
    w[2 * k + i] = M20 * t0 + M21 * t1 + M22 * t2;
  }
  return cond;
}

// Gradient (n by 2, rows are channels) of the linear interpolant of one subface, added to out.
template <typename Grad>
inline void addLinearGradient(Eigen::Vector2d const& pa, Eigen::Vector2d const& pb,
                              Eigen::Vector2d const& pc, double const* va, double const* vb,
                              double const* vc, int n, Grad& out) {
  Eigen::Matrix2d E;
  E.col(0) = pb - pa;
  E.col(1) = pc - pa;
  Eigen::Matrix2d const Einv = E.inverse();
  for (int c = 0; c < n; ++c) {
    double const d1 = vb[c] - va[c], d2 = vc[c] - va[c];
    out(c, 0) += d1 * Einv(0, 0) + d2 * Einv(1, 0);
    out(c, 1) += d1 * Einv(0, 1) + d2 * Einv(1, 1);
  }
}

// IMT of one subface from its gradient G (n by 2): area * G^T G.
template <typename Grad>
inline void addImt(Grad const& grad, double area, Eigen::Matrix2d& imt) {
  imt.noalias() += area * (grad.transpose() * grad);
}

Status validateOptions(TensorOptions const& o) {
  if (o.subdivision_levels < 1 || o.subdivision_levels > 5)
    return invalidArgument("subdivision_levels: must be in 1..5, got " +
                           std::to_string(o.subdivision_levels));
  if (o.fit_points < 6 || o.fit_points > kMaxFitPoints)
    return invalidArgument("fit_points: must be in 6.." + std::to_string(kMaxFitPoints) + ", got " +
                           std::to_string(o.fit_points));
  if (o.fit_levels < 0 || o.fit_levels > o.subdivision_levels)
    return invalidArgument("fit_levels: must be in 0..subdivision_levels (" +
                           std::to_string(o.subdivision_levels) + "), got " + std::to_string(o.fit_levels));
  if (o.threads < 0) return invalidArgument("threads: must be >= 0");
  if (o.batch_size < 1) return invalidArgument("batch_size: must be >= 1");
  return Status::ok();
}

}  // namespace

// ----------------------------------------------------------------------------- public kernels

Eigen::Matrix<double, 3, Eigen::Dynamic> fitQuadraticHessians(Eigen::MatrixXd const& positions,
                                                              Eigen::MatrixXd const& values) {
  assert(positions.cols() == 2 && positions.rows() == values.rows());
  int const k = static_cast<int>(positions.rows());
  std::vector<double> px(k), py(k), w(3 * static_cast<size_t>(k)), scratch(2 * static_cast<size_t>(k));
  for (int i = 0; i < k; ++i) {
    px[i] = positions(i, 0);
    py[i] = positions(i, 1);
  }
  hessianOperator(k, px.data(), py.data(), w.data(), scratch.data());
  Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> const W(w.data(), 3, k);
  return W * values;
}

Eigen::Matrix3d hessianOuterSum(Eigen::Matrix<double, 3, Eigen::Dynamic> const& h) {
  return h * h.transpose();
}

Eigen::Matrix2d linearGradientImt(Eigen::Matrix<double, 3, 2> const& corners,
                                  Eigen::MatrixXd const& values, double area) {
  assert(values.rows() == 3);
  int const n = static_cast<int>(values.cols());
  Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor> v = values;
  Eigen::MatrixX2d grad = Eigen::MatrixX2d::Zero(n, 2);
  addLinearGradient(corners.row(0).transpose(), corners.row(1).transpose(), corners.row(2).transpose(),
                    v.row(0).data(), v.row(1).data(), v.row(2).data(), n, grad);
  Eigen::Matrix2d imt = Eigen::Matrix2d::Zero();
  addImt(grad, area, imt);
  return imt;
}

// ----------------------------------------------------------------------------- sampling layout

struct TensorSampling::Impl {
  TensorOptions options;
  int N = 8;   // segments per edge
  int S = 45;  // subvertices per face
  MatrixX3d V;
  MatrixX3i F;
  std::vector<int> weld;
  FaceAdjacency adj;
  std::vector<SurfacePoint> points;
  std::vector<int> lattice_sample;  // #F * S: sample index of each face's subvertex
  // Subface corner lattice indices (shared by all faces).
  std::vector<std::array<int, 3>> subface_corners;
  // The fit subfaces' centroids (fit_levels' subdivision) in lattice units (a, b).
  std::vector<Eigen::Vector2d> fit_centroid;
  // Per fit subface: f's own subvertices (lattice indices) by increasing distance from its centroid
  // in an equilateral triangle. Real faces order them differently, but mostly alike: visiting them
  // in this order makes the insertion of the nearest ones into a sorted list cheap.
  std::vector<std::vector<int>> own_order;
  // Per subface: bit k set when one of its sides lies on the face's edge k (opposite corner k),
  // i.e. two of its corners have barycentric coordinate k zero: exact, from the lattice.
  std::vector<uint8_t> subface_sides;
  // A neighbour's subvertices off the shared edge by lattice row t = 1..N (t steps from the edge):
  // row t holds N − t + 1 of them, at [row_start[t], row_start[t + 1]) of the block's N(N + 1)/2.
  std::vector<int> row_start;
};

TensorSampling::TensorSampling(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
TensorSampling::TensorSampling(TensorSampling&&) noexcept = default;
TensorSampling& TensorSampling::operator=(TensorSampling&&) noexcept = default;
TensorSampling::~TensorSampling() = default;

std::vector<SurfacePoint> const& TensorSampling::points() const { return impl_->points; }
int TensorSampling::numSubfaces() const { return impl_->N * impl_->N; }
int TensorSampling::numSubvertices() const { return impl_->S; }
int TensorSampling::numFitSubfaces() const { return static_cast<int>(impl_->fit_centroid.size()); }
std::vector<uint8_t> const& TensorSampling::subfaceSides() const { return impl_->subface_sides; }
std::vector<int> const& TensorSampling::latticeSamples() const { return impl_->lattice_sample; }

Result<TensorSampling> TensorSampling::build(Mesh const& mesh, TensorOptions const& options) {
  if (Status st = validateOptions(options); !st) return st;
  int const nv = mesh.numVertices(), nf = mesh.numFaces();
  if (!mesh.V.allFinite()) return invalidArgument("mesh.V: non-finite vertex position");
  for (int f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c)
      if (mesh.F(f, c) < 0 || mesh.F(f, c) >= nv)
        return invalidArgument("mesh.F: face " + std::to_string(f) + " has vertex index " +
                               std::to_string(mesh.F(f, c)) + " out of range");
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.options = options;
  m.N = 1 << options.subdivision_levels;
  int const N = m.N;
  m.S = (N + 1) * (N + 2) / 2;
  int const S = m.S;
  m.V = mesh.V;
  m.F = mesh.F;
  m.weld = weldByPosition(mesh);
  m.adj = faceAdjacency(mesh, m.weld);

  m.row_start.assign(static_cast<size_t>(N) + 2, 0);
  for (int t = 1; t <= N; ++t) m.row_start[static_cast<size_t>(t) + 1] = m.row_start[static_cast<size_t>(t)] + N - t + 1;

  // Subfaces of the lattice: "up" (a,b),(a+1,b),(a,b+1) and "down" (a+1,b),(a+1,b+1),(a,b+1).
  for (int b = 0; b < N; ++b) {
    for (int a = 0; a + b < N; ++a) {
      m.subface_corners.push_back(
          {latticeIndex(N, a, b), latticeIndex(N, a + 1, b), latticeIndex(N, a, b + 1)});
      if (a + b + 2 <= N) {
        m.subface_corners.push_back({latticeIndex(N, a + 1, b), latticeIndex(N, a + 1, b + 1),
                                     latticeIndex(N, a, b + 1)});
      }
    }
  }

  for (auto const& cr : m.subface_corners) {
    int mask[3];
    for (int c = 0; c < 3; ++c) {
      // Lattice index -> (a, b): row b starts at latticeIndex(N, 0, b).
      int b = 0;
      while (b < N && latticeIndex(N, 0, b + 1) <= cr[c]) ++b;
      int const a = cr[c] - latticeIndex(N, 0, b);
      mask[c] = (N - a - b == 0 ? 1 : 0) | (a == 0 ? 2 : 0) | (b == 0 ? 4 : 0);
    }
    m.subface_sides.push_back(static_cast<uint8_t>((mask[0] & mask[1]) | (mask[1] & mask[2]) | (mask[2] & mask[0])));
  }

  // The fit subfaces: the "up" and "down" subfaces of a coarser lattice, in the same order, their
  // centroids in units of the fine one (the subfaces themselves at subdivision_levels).
  int const fit_levels = options.fit_levels == 0 ? options.subdivision_levels : options.fit_levels;
  {
    int const M = 1 << fit_levels;
    double const unit = static_cast<double>(N) / M;
    for (int b = 0; b < M; ++b)
      for (int a = 0; a + b < M; ++a) {
        m.fit_centroid.emplace_back((a + 1.0 / 3) * unit, (b + 1.0 / 3) * unit);
        if (a + b + 2 <= M) m.fit_centroid.emplace_back((a + 2.0 / 3) * unit, (b + 2.0 / 3) * unit);
      }
    Eigen::Vector2d const q1(1, 0), q2(0.5, std::sqrt(3.0) / 2);  // equilateral lattice steps
    for (Eigen::Vector2d const& cen : m.fit_centroid) {
      Eigen::Vector2d const c = cen.x() * q1 + cen.y() * q2;
      std::vector<std::pair<double, int>> by;
      for (int b = 0; b <= N; ++b)
        for (int a = 0; a + b <= N; ++a)
          by.emplace_back((a * q1 + b * q2 - c).squaredNorm(), latticeIndex(N, a, b));
      std::sort(by.begin(), by.end());
      std::vector<int> order;
      for (auto const& [d, i] : by) order.push_back(i);
      m.own_order.push_back(std::move(order));
    }
  }

  // Global sample index: one sample per welded vertex, N-1 per welded edge, the rest per face.
  m.lattice_sample.assign(static_cast<size_t>(nf) * S, -1);
  std::vector<int> vertex_sample(nv, -1);
  std::unordered_map<uint64_t, int> edge_first;  // welded (min, max) -> first sample index
  edge_first.reserve(static_cast<size_t>(nf) * 2);
  size_t const interior = static_cast<size_t>((N - 1) * (N - 2) / 2);
  m.points.reserve(static_cast<size_t>(nv) + static_cast<size_t>(nf) * (interior + 3 * (N - 1) / 2 + 1));
  for (int f = 0; f < nf; ++f) {
    for (int b = 0; b <= N; ++b) {
      for (int a = 0; a + b <= N; ++a) {
        int const w[3] = {N - a - b, a, b};
        int const zeros = (w[0] == 0) + (w[1] == 0) + (w[2] == 0);
        int id;
        if (zeros == 2) {
          int const c = w[0] ? 0 : (w[1] ? 1 : 2);
          int const v = m.weld[mesh.F(f, c)];
          if (vertex_sample[v] < 0) {
            vertex_sample[v] = static_cast<int>(m.points.size());
            SurfacePoint p;
            p.face = f;
            p.bary = Eigen::Vector3d::Zero();
            p.bary[c] = 1.0;
            m.points.push_back(p);
          }
          id = vertex_sample[v];
        } else if (zeros == 1) {
          int const opp = w[0] == 0 ? 0 : (w[1] == 0 ? 1 : 2);
          int const ca = (opp + 1) % 3, cb = (opp + 2) % 3;
          int const va = m.weld[mesh.F(f, ca)], vb = m.weld[mesh.F(f, cb)];
          // Corner of the smaller welded vertex is the edge's origin; step m counts towards the other.
          int const clo = va <= vb ? ca : cb, chi = va <= vb ? cb : ca;
          uint64_t const key = (static_cast<uint64_t>(std::min(va, vb)) << 32) |
                               static_cast<uint32_t>(std::max(va, vb));
          auto [it, inserted] = edge_first.emplace(key, static_cast<int>(m.points.size()));
          if (inserted) {
            for (int step = 1; step < N; ++step) {
              SurfacePoint p;
              p.face = f;
              p.bary = Eigen::Vector3d::Zero();
              p.bary[clo] = static_cast<double>(N - step) / N;
              p.bary[chi] = static_cast<double>(step) / N;
              m.points.push_back(p);
            }
          }
          id = it->second + (w[chi] - 1);
        } else {
          id = static_cast<int>(m.points.size());
          SurfacePoint p;
          p.face = f;
          p.bary = Eigen::Vector3d(w[0], w[1], w[2]) / N;
          m.points.push_back(p);
        }
        m.lattice_sample[static_cast<size_t>(f) * S + latticeIndex(N, a, b)] = id;
      }
    }
  }
  return TensorSampling(std::move(impl));
}

void TensorSampling::stencil(int f, Stencil& out) const {
  Impl const& m = *impl_;
  int const N = m.N, S = m.S;
  auto pos = [&](int v) -> Eigen::Vector3d { return m.V.row(v).transpose(); };
  Eigen::Vector3d const p0 = pos(m.F(f, 0)), p1 = pos(m.F(f, 1)), p2 = pos(m.F(f, 2));
  out.area = 0.5 * (p1 - p0).cross(p2 - p0).norm();
  out.position.clear();
  out.sample.clear();
  out.fit.clear();
  out.corners.clear();
  CanonicalFrame fr = canonicalTriangle(p0, p1, p2);
  out.valid = fr.valid;
  if (!fr.valid) {
    out.X.setZero();
    return;
  }
  out.X = fr.edge_matrix;
  double const invN = 1.0 / N;
  // Own subvertices.
  Eigen::Vector2d const e1 = fr.x[1] * invN, e2 = fr.x[2] * invN;
  int const* own = &m.lattice_sample[static_cast<size_t>(f) * S];
  for (int b = 0; b <= N; ++b) {
    for (int a = 0; a + b <= N; ++a) {
      out.position.push_back(a * e1 + b * e2);
      out.sample.push_back(own[latticeIndex(N, a, b)]);
    }
  }
  // Neighbours' subvertices off the shared edge, unfolded. Each block lies across the edge line
  // (a, dir) from f, so no point of it is nearer to a point of f than that line.
  int block_begin[3] = {0, 0, 0}, block_end[3] = {0, 0, 0};
  Eigen::Vector2d line_a[3], line_dir[3];
  // Per block i, its candidates row by row (Impl::row_start): rows[i * per_block + row_start[t] ..).
  // Scratch kept per thread (faces are stencilled by the thousand, one after the other).
  int const per_block = m.row_start[static_cast<size_t>(N) + 1];
  thread_local std::vector<int> rows, cursor;
  rows.resize(3 * static_cast<size_t>(per_block));
  double row_step[3] = {0, 0, 0};
  for (int i = 0; i < 3; ++i) {
    block_begin[i] = block_end[i] = static_cast<int>(out.position.size());
    line_a[i] = fr.x[(i + 1) % 3];
    line_dir[i] = (fr.x[(i + 2) % 3] - fr.x[(i + 1) % 3]).normalized();
    int const n = m.adj.neighbour[f][i];
    int const j = m.adj.neighbour_edge[f][i];
    if (n < 0 || j < 0) continue;
    int const fa = m.F(f, (i + 1) % 3), fb = m.F(f, (i + 2) % 3);
    int const na = m.F(n, (j + 1) % 3), nb = m.F(n, (j + 2) % 3);
    Eigen::Vector2d corner[3];
    if (m.weld[na] == m.weld[fa] && m.weld[nb] == m.weld[fb]) {
      corner[(j + 1) % 3] = fr.x[(i + 1) % 3];
      corner[(j + 2) % 3] = fr.x[(i + 2) % 3];
    } else if (m.weld[na] == m.weld[fb] && m.weld[nb] == m.weld[fa]) {
      corner[(j + 1) % 3] = fr.x[(i + 2) % 3];
      corner[(j + 2) % 3] = fr.x[(i + 1) % 3];
    } else {
      continue;
    }
    corner[j] = unfoldPoint(pos(m.F(n, j)), pos(fa), pos(fb), fr.x[(i + 1) % 3],
                            fr.x[(i + 2) % 3], fr.x[i]);
    if (!corner[j].allFinite()) continue;
    int const* ns = &m.lattice_sample[static_cast<size_t>(n) * S];
    Eigen::Vector2d const d1 = (corner[1] - corner[0]) * invN, d2 = (corner[2] - corner[0]) * invN;
    cursor = m.row_start;
    for (int b = 0; b <= N; ++b) {
      for (int a = 0; a + b <= N; ++a) {
        int const w[3] = {N - a - b, a, b};
        if (w[j] == 0) continue;  // on the shared edge: already one of f's own subvertices
        rows[static_cast<size_t>(i * per_block + cursor[static_cast<size_t>(w[j])]++)] = static_cast<int>(out.position.size());
        out.position.push_back(corner[0] + a * d1 + b * d2);
        out.sample.push_back(ns[latticeIndex(N, a, b)]);
      }
    }
    // Lattice row t of the neighbour (w[j] = t) lies on the line parallel to the shared edge at t
    // steps of its altitude / N beyond it.
    Eigen::Vector2d const apex = corner[j] - line_a[i];
    row_step[i] = std::abs(line_dir[i].x() * apex.y() - line_dir[i].y() * apex.x()) * invN;
    block_end[i] = static_cast<int>(out.position.size());
  }
  int const count = static_cast<int>(out.position.size());
  int const k = std::min(m.options.fit_points, count);
  int const nfit = static_cast<int>(m.fit_centroid.size());
  out.fit_offset.resize(static_cast<size_t>(nfit) + 1);
  out.fit_centre.resize(nfit);
  out.fit.clear();
  out.weights.clear();
  out.conditioning.resize(nfit);
  out.corners = m.subface_corners;
  double best_d[kMaxFitPoints];
  int best_i[kMaxFitPoints];
  double px[kMaxFitPoints], py[kMaxFitPoints], w[3 * kMaxFitPoints], scratch[2 * kMaxFitPoints];
  std::vector<std::pair<double, int>> all;  // rare path: every candidate by distance
  for (int sf = 0; sf < nfit; ++sf) {
    out.fit_offset[sf] = static_cast<int>(out.fit.size());
    Eigen::Vector2d const c = m.fit_centroid[sf].x() * e1 + m.fit_centroid[sf].y() * e2;
    out.fit_centre[sf] = c;
    int filled = 0;
    // Keeps the k nearest candidates seen, sorted by (distance, index): lower indices win ties
    // whatever the order candidates are visited in.
    auto offer = [&](int i) {
      double const d = (out.position[i] - c).squaredNorm();
      if (filled == k && !(d < best_d[k - 1] || (d == best_d[k - 1] && i < best_i[k - 1]))) return;
      int at = filled == k ? k - 1 : filled;
      while (at > 0 && (best_d[at - 1] > d || (best_d[at - 1] == d && best_i[at - 1] > i))) {
        best_d[at] = best_d[at - 1];
        best_i[at] = best_i[at - 1];
        --at;
      }
      best_d[at] = d;
      best_i[at] = i;
      if (filled < k) ++filled;
    };
    for (int i : m.own_order[sf]) offer(i);
    for (int i = 0; i < 3; ++i) {
      if (block_end[i] == block_begin[i]) continue;
      Eigen::Vector2d const r = c - line_a[i];
      double const dl = line_dir[i].x() * r.y() - line_dir[i].y() * r.x();
      // Skipping is exact: every point of the block is at least this far, and equal distances lose
      // ties to the lower indices already held.
      if (filled == k && !(dl * dl < best_d[k - 1])) continue;
      // Row by row away from the edge; a row whose line lies farther than the k-th nearest (with a
      // margin for rounding, and strictly: a point there could not even tie) is skipped with all
      // rows beyond it.
      for (int t = 1; t <= N; ++t) {
        double const bound = std::abs(dl) + t * row_step[i];
        if (filled == k && bound * bound > best_d[k - 1] * (1 + 1e-9)) break;
        for (int q = m.row_start[static_cast<size_t>(t)]; q < m.row_start[static_cast<size_t>(t) + 1]; ++q)
          offer(rows[static_cast<size_t>(i * per_block + q)]);
      }
    }
    int used = k;
    for (int i = 0; i < k; ++i) {
      px[i] = out.position[best_i[i]].x();
      py[i] = out.position[best_i[i]].y();
    }
    double cond = hessianOperator(k, px, py, w, scratch);
    if (cond < kMinConditioning && k < count) {
      // The nearest points determine no quadratic (e.g. a sliver face: they lie on two lines): add
      // the next nearest ones until they do (at most kMaxFitPoints).
      all.clear();
      for (int i = 0; i < count; ++i) all.emplace_back((out.position[i] - c).squaredNorm(), i);
      int const cap = std::min(count, kMaxFitPoints);
      std::partial_sort(all.begin(), all.begin() + cap, all.end());
      for (int kk = k + 1; kk <= cap; ++kk) {
        for (int i = 0; i < kk; ++i) {
          best_i[i] = all[i].second;
          px[i] = out.position[best_i[i]].x();
          py[i] = out.position[best_i[i]].y();
        }
        used = kk;
        cond = hessianOperator(kk, px, py, w, scratch);
        if (cond >= kMinConditioning) break;
      }
    }
    out.conditioning[sf] = cond;
    for (int i = 0; i < used; ++i) {
      out.fit.push_back(best_i[i]);
      out.weights.emplace_back(w[i], w[used + i], w[2 * used + i]);
    }
  }
  out.fit_offset[nfit] = static_cast<int>(out.fit.size());
}

// ----------------------------------------------------------------------------- computeFaceTensors

namespace {

// Faces [fbegin, fend) of t: H~ (Σ over subfaces of the fitted Hessians' outer products times the
// subface area), the IMT of the subfaces' linear interpolants, and the edge gradients (the mean
// gradient of the subfaces with a side on each edge). values: row-major #samples by n; C = n, or
// Eigen::Dynamic for any n.
template <int C>
void fitFaces(TensorSampling const& sampling, double const* values, int n, int fbegin, int fend,
              FaceTensors& t) {
  using Grad = Eigen::Matrix<double, C, 2, C == 1 ? Eigen::RowMajor : Eigen::ColMajor>;
  int const nsub = sampling.numSubfaces(), nfit = sampling.numFitSubfaces();
  std::vector<uint8_t> const& sides = sampling.subfaceSides();
  TensorSampling::Stencil st;
  std::vector<double> h(3 * static_cast<size_t>(n));
  Grad grad(n, 2);
  for (int f = fbegin; f < fend; ++f) {
    sampling.stencil(f, st);
    t.area[f] = st.area;
    if (!st.valid) continue;
    t.X[f] = st.X;
    double const sub_area = st.area / nsub;
    Eigen::Matrix3d hsum = Eigen::Matrix3d::Zero();
    for (int sf = 0; sf < nfit; ++sf) {
      std::fill(h.begin(), h.end(), 0.0);
      for (int e = st.fit_offset[sf]; e < st.fit_offset[sf + 1]; ++e) {
        double const* v = &values[static_cast<size_t>(st.sample[st.fit[e]]) * n];
        Eigen::Vector3d const& wt = st.weights[e];
        for (int c = 0; c < (C == Eigen::Dynamic ? n : C); ++c) {
          h[3 * c] += wt[0] * v[c];
          h[3 * c + 1] += wt[1] * v[c];
          h[3 * c + 2] += wt[2] * v[c];
        }
      }
      for (int c = 0; c < (C == Eigen::Dynamic ? n : C); ++c) {
        double const a = h[3 * c], b = h[3 * c + 1], d = h[3 * c + 2];
        hsum(0, 0) += a * a;
        hsum(0, 1) += a * b;
        hsum(0, 2) += a * d;
        hsum(1, 1) += b * b;
        hsum(1, 2) += b * d;
        hsum(2, 2) += d * d;
      }
    }
    hsum(1, 0) = hsum(0, 1);
    hsum(2, 0) = hsum(0, 2);
    hsum(2, 1) = hsum(1, 2);
    t.htilde[f] = hsum * (st.area / nfit);
    Eigen::Matrix2d imt = Eigen::Matrix2d::Zero();
    int edge_count[3] = {0, 0, 0};
    for (int sf = 0; sf < nsub; ++sf) {
      // The subface's linear gradient: its IMT, and the edge gradients of the edges it sits on.
      auto const& cr = st.corners[sf];
      grad.setZero();
      addLinearGradient(st.position[cr[0]], st.position[cr[1]], st.position[cr[2]],
                        &values[static_cast<size_t>(st.sample[cr[0]]) * n],
                        &values[static_cast<size_t>(st.sample[cr[1]]) * n],
                        &values[static_cast<size_t>(st.sample[cr[2]]) * n], n, grad);
      addImt(grad, sub_area, imt);
      if (int const side = sides[static_cast<size_t>(sf)]; side != 0) {
        for (int k = 0; k < 3; ++k) {
          if (side & (1 << k)) {
            t.edge_gradient.middleRows((3 * static_cast<Eigen::Index>(f) + k) * n, n) += grad;
            ++edge_count[k];
          }
        }
      }
    }
    for (int k = 0; k < 3; ++k)
      if (edge_count[k] > 0)
        t.edge_gradient.middleRows((3 * static_cast<Eigen::Index>(f) + k) * n, n) /= edge_count[k];
    t.imt[f] = imt;
  }
}

}  // namespace

Result<FaceTensors> computeFaceTensors(Mesh const& mesh, Signal const& signal,
                                       TensorOptions const& options,
                                       ProgressCallback const& progress) {
  Result<TensorSampling> sampling_r = TensorSampling::build(mesh, options);
  if (!sampling_r) return sampling_r.status();
  TensorSampling const& sampling = sampling_r.value();
  int const nf = mesh.numFaces();
  int const n = signal.channels();
  int const threads = resolveThreads(options.threads);
  if (n < 1) return invalidArgument("signal: channels() must be >= 1");

  // 1. Sample the signal once per distinct surface point, in big batches.
  std::vector<SurfacePoint> const& points = sampling.points();
  size_t const np = points.size();
  std::vector<double> values(np * static_cast<size_t>(n));  // row-major #samples by n
  size_t const batch = static_cast<size_t>(options.batch_size);
  int const batches = static_cast<int>((np + batch - 1) / batch);
  std::atomic<bool> bad_value{false};
  auto evalBatch = [&](int64_t bi) {
    size_t const begin = static_cast<size_t>(bi) * batch, end = std::min(np, begin + batch);
    std::vector<SurfacePoint> const part(points.begin() + static_cast<ptrdiff_t>(begin),
                                         points.begin() + static_cast<ptrdiff_t>(end));
    Eigen::MatrixXd out;
    signal.evaluateMany(part, out);
    if (out.rows() != static_cast<Eigen::Index>(end - begin) || out.cols() != n || !out.allFinite()) {
      bad_value.store(true);
      return;
    }
    for (size_t i = begin; i < end; ++i)
      for (int c = 0; c < n; ++c)
        values[i * n + c] = out(static_cast<Eigen::Index>(i - begin), c);
  };
  if (!report(progress, {"tensors", 0.0, 0, 0, "sampling signal"}))
    return cancelled("tensors: cancelled");
  bool const sampled = parallelFor(batches, threads, evalBatch, [&](double done) {
    return report(progress, {"tensors", 0.8 * done, 0, 0, "sampling signal"});
  });
  if (!sampled) return cancelled("tensors: cancelled");
  if (bad_value.load())
    return invalidArgument("signal: evaluateMany returned a non-finite value or a wrong shape");

  // 2. Fit per face (faces are independent: any partition gives the same result).
  FaceTensors t;
  t.htilde.assign(nf, Eigen::Matrix3d::Zero());
  t.imt.assign(nf, Eigen::Matrix2d::Zero());
  t.X.assign(nf, Eigen::Matrix2d::Zero());
  t.area.assign(nf, 0.0);
  t.channels = n;
  t.edge_gradient.setZero(3 * static_cast<Eigen::Index>(nf) * n, 2);
  constexpr int kChunk = 256;
  int const chunks = (nf + kChunk - 1) / kChunk;
  auto fitChunk = [&](int64_t chunk) {
    int const fbegin = static_cast<int>(chunk) * kChunk, fend = std::min(nf, fbegin + kChunk);
    switch (n) {  // the common channel counts with fixed-size arithmetic
      case 1: fitFaces<1>(sampling, values.data(), n, fbegin, fend, t); break;
      case 3: fitFaces<3>(sampling, values.data(), n, fbegin, fend, t); break;
      case 4: fitFaces<4>(sampling, values.data(), n, fbegin, fend, t); break;
      default: fitFaces<Eigen::Dynamic>(sampling, values.data(), n, fbegin, fend, t); break;
    }
  };
  bool const fitted = parallelFor(chunks, threads, fitChunk, [&](double done) {
    return report(progress, {"tensors", 0.8 + 0.2 * done, 0, 0, "fitting"});
  });
  if (!fitted) return cancelled("tensors: cancelled");
  if (options.keep_samples) {
    auto kept = std::make_shared<LatticeSamples>();
    kept->N = 1 << options.subdivision_levels;
    kept->channels = n;
    kept->sample = sampling.latticeSamples();
    kept->values = std::move(values);
    t.samples = std::move(kept);
  }
  return t;
}

}  // namespace sigparam
