#include "sigparam/bake/lsq_texels.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <vector>

#include "sigparam/util/parallel.h"

namespace sigparam {
namespace {

// The stencil of the normal equations: offsets (di, dj) of texels coupled to a texel.
constexpr int kTaps = 13;
constexpr std::array<int, kTaps> kDi = {-1, 0, 1, -1, 0, 1, -1, 0, 1, -2, 2, 0, 0};
constexpr std::array<int, kTaps> kDj = {-1, -1, -1, 0, 0, 0, 1, 1, 1, 0, 0, -2, 2};
constexpr int kCentre = 4;

int tapOf(int di, int dj) {
  if (di >= -1 && di <= 1 && dj >= -1 && dj <= 1) return (dj + 1) * 3 + (di + 1);
  if (dj == 0) return di < 0 ? 9 : 10;
  return dj < 0 ? 11 : 12;
}

// A chart id per face: faces connected through shared vertex indices (seams are duplicated
// vertices, so a chart's faces share vertices and two charts share none).
std::vector<int> chartOfFace(Mesh const& mesh) {
  int const nv = static_cast<int>(mesh.V.rows()), nf = mesh.numFaces();
  std::vector<int> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (int f = 0; f < nf; ++f)
    for (int c = 1; c < 3; ++c) {
      int a = find(mesh.F(f, 0)), b = find(mesh.F(f, c));
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  std::vector<int> chart(nf);
  for (int f = 0; f < nf; ++f) chart[f] = find(mesh.F(f, 0));
  return chart;
}

// Face f's area in texels.
double texelArea(Mesh const& mesh, int f, int width, int height) {
  Eigen::Vector2d const a = mesh.UV.row(mesh.F(f, 0)), b = mesh.UV.row(mesh.F(f, 1)), c = mesh.UV.row(mesh.F(f, 2));
  return 0.5 * std::abs((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x()) * width * height;
}

// Quadrature of face f: the centroids of its L×L subdivision (L² subtriangles), L from its UV area.
int subdivisionOf(double texels, double density) {
  double const l = std::ceil(std::sqrt(std::max(texels * density, 1.0)));
  return static_cast<int>(std::min(l, 4096.0));
}

// Rows b0 ≤ b < b1 of face's quadrature: the centroids of its L×L subdivision (L² subtriangles):
// in row b the upward subtriangles (a, b), a + b ≤ L − 1, and the downward ones, a + b ≤ L − 2,
// in barycentric coordinates (the weights of corners 1 and 2), each 1/L² of the face.
template <typename Fn>
void forEachQuadraturePoint(int L, int b0, int b1, Fn&& fn) {
  double const inv = 1.0 / L;
  for (int b = b0; b < b1; ++b)
    for (int a = 0; a + b < L; ++a) {
      fn((a + 1.0 / 3) * inv, (b + 1.0 / 3) * inv);
      if (a + b + 1 < L) fn((a + 2.0 / 3) * inv, (b + 2.0 / 3) * inv);
    }
}

// Rows b0 ≤ b < b1 of the subvertices of face's N × N lattice: in row b the points (a, b),
// a + b ≤ N, at barycentric coordinates ((N − a − b) / N, a / N, b / N) (exact: N is a power of
// two, and what a lattice signal recognizes).
template <typename Fn>
void forEachLatticePoint(int N, int b0, int b1, Fn&& fn) {
  for (int b = b0; b < b1; ++b)
    for (int a = 0; a + b <= N; ++a) fn(Eigen::Vector3d(N - a - b, a, b) / N);
}

// The share of its face that lattice point `bary` (of forEachLatticePoint) weighs, times 3N²: the
// number of the lattice's subtriangles it is a corner of (1 at a corner of the face, 3 on an
// edge, 6 inside).
int latticeMultiplicity(Eigen::Vector3d const& bary) {
  int const zeros = (bary[0] == 0) + (bary[1] == 0) + (bary[2] == 0);
  return zeros == 2 ? 1 : zeros == 1 ? 3 : 6;
}

// The points of face f's quadrature row b: 2(L − b) − 1 centroids, or N − b + 1 lattice points.
int64_t rowPoints(int L, bool lattice, int b) { return lattice ? L - b + 1 : 2 * (L - b) - 1; }

// A piece of the quadrature evaluated at once: rows [b0, b1) of face f.
struct Piece {
  int f, b0, b1;
};

struct Footprint {
  int t[4];
  double w[4];
  int di, dj;  // texel t[1] is di to the right of t[0], t[2] dj below (0 where clamped at the edge)
};

// docs/FORMAT.md §3: the four texels of the bilinear reconstruction at (u, v) and their weights.
Footprint footprint(double u, double v, int width, int height) {
  double const x = u * width - 0.5, y = v * height - 0.5;
  double const fi = std::floor(x), fj = std::floor(y);
  double const fx = x - fi, fy = y - fj;
  auto clampi = [](double q, int n) { return static_cast<int>(std::clamp(q, 0.0, static_cast<double>(n - 1))); };
  int const i0 = clampi(fi, width), i1 = clampi(fi + 1, width);
  int const j0 = clampi(fj, height), j1 = clampi(fj + 1, height);
  Footprint p;
  p.t[0] = j0 * width + i0;
  p.t[1] = j0 * width + i1;
  p.t[2] = j1 * width + i0;
  p.t[3] = j1 * width + i1;
  p.w[0] = (1 - fy) * (1 - fx);
  p.w[1] = (1 - fy) * fx;
  p.w[2] = fy * (1 - fx);
  p.w[3] = fy * fx;
  p.di = i1 - i0;
  p.dj = j1 - j0;
  return p;
}

constexpr int64_t kBlock = 4096;  // unknowns per block of the solve's parallel loops and sums
// Up to this many unknowns the channels are solved at once (step 4): their vectors, 6 per channel,
// take at most 6 · 8 B · 2^16 = 3 MiB each.
constexpr int64_t kChannelsAtOnceMaxUnknowns = int64_t{1} << 16;

}  // namespace

double quadratureDensity(Mesh const& mesh, int width, int height, LsqTexelOptions const& o) {
  double area = 0;
  for (int f = 0; f < mesh.numFaces(); ++f) area += texelArea(mesh, f, width, height);
  double const lo = o.points_per_texel, hi = std::max(o.points_per_texel, o.max_points_per_texel);
  if (!(area > 0) || !std::isfinite(area)) return lo;
  return std::clamp(o.quadrature_points / area, lo, hi);
}

Status solveLeastSquaresTexels(Mesh const& mesh, Signal const& signal, SignalEncoding const& encoding,
                               Image& image, LsqTexelOptions const& o, ProgressCallback const& progress) {
  if (!mesh.hasUV()) return invalidArgument("least-squares texels: the mesh has no UVs");
  int const C = signal.channels();
  if (image.channels != C || image.width < 1 || image.height < 1 ||
      image.data.size() != static_cast<size_t>(image.width) * image.height * C)
    return invalidArgument("least-squares texels: the image does not match the signal's channels");
  if (!(o.points_per_texel >= 1) || !(o.max_points_per_texel >= 1) || !(o.quadrature_points >= 0) ||
      !(o.smoothness >= 0) || o.max_iterations < 0 || !(o.tolerance > 0))
    return invalidArgument(
        "least-squares texels: points_per_texel >= 1, max_points_per_texel >= 1, quadrature_points >= 0, "
        "smoothness >= 0, tolerance > 0");
  if (o.quantize_bits != 0 && o.quantize_bits != 8 && o.quantize_bits != 16)
    return invalidArgument("least-squares texels: quantize_bits is 0, 8 or 16");
  if (o.lattice < 0 || o.lattice > 4096 || (o.lattice & (o.lattice - 1)) != 0)
    return invalidArgument("least-squares texels: lattice is 0 or a power of two up to 4096");
  if (Status s = validateEncoding(encoding, C); !s) return s;
  int const W = image.width, H = image.height, nf = mesh.numFaces();
  ProgressTicker tick(progress, "bake");

  // 1. Which texels the footprints of a chart's points touch, and which chart alone (-2: several):
  //    texel (i, j) is in the footprint of the points with ⌊x⌋ ∈ {i − 1, i}, ⌊y⌋ ∈ {j − 1, j}
  //    (x = uW − 0.5, y = vH − 0.5), i.e. the square [i − 1, i + 1] × [j − 1, j + 1] meeting the
  //    face's triangle in those coordinates (the image's outermost texels also hold the clamped
  //    footprints beyond the edge). Texels the quadrature points weigh little or not at all are held
  //    by the smoothness term and the warm start.
  std::vector<int> const chart = chartOfFace(mesh);
  std::vector<int> owner(static_cast<size_t>(W) * H, -1);
  // Per face its L, or its lattice's N (on_lattice).
  std::vector<int> levels(nf);
  std::vector<char> on_lattice(nf, 0);
  double const density = quadratureDensity(mesh, W, H, o);
  for (int f = 0; f < nf; ++f) {
    levels[f] = subdivisionOf(texelArea(mesh, f, W, H), density);
    if (o.lattice > 0 && levels[f] <= o.lattice) {
      // The coarsest of the lattice's power-of-two coarsenings (their subvertices are the lattice's)
      // at least as fine as L.
      int n = 1;
      while (n < levels[f]) n *= 2;
      levels[f] = n;
      on_lattice[f] = 1;
    }
    Eigen::Vector2d q[3];
    for (int c = 0; c < 3; ++c) q[c] = Eigen::Vector2d(mesh.UV(mesh.F(f, c), 0) * W - 0.5, mesh.UV(mesh.F(f, c), 1) * H - 0.5);
    double const x0 = std::min({q[0].x(), q[1].x(), q[2].x()}), x1 = std::max({q[0].x(), q[1].x(), q[2].x()});
    double const y0 = std::min({q[0].y(), q[1].y(), q[2].y()}), y1 = std::max({q[0].y(), q[1].y(), q[2].y()});
    if (!std::isfinite(x0 + x1 + y0 + y1)) return invalidArgument("least-squares texels: non-finite UVs");
    int const i0 = std::max(0, static_cast<int>(std::floor(x0))), i1 = std::min(W - 1, static_cast<int>(std::ceil(x1)) + 1);
    int const j0 = std::max(0, static_cast<int>(std::floor(y0))), j1 = std::min(H - 1, static_cast<int>(std::ceil(y1)) + 1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        // The square, extended past the image's edge for the outermost texels (clamping).
        double const sx0 = i == 0 ? -1e300 : i - 1, sx1 = i == W - 1 ? 1e300 : i + 1;
        double const sy0 = j == 0 ? -1e300 : j - 1, sy1 = j == H - 1 ? 1e300 : j + 1;
        if (x1 < sx0 || x0 > sx1 || y1 < sy0 || y0 > sy1) continue;
        // Separating axes: the triangle's edge normals (the box's axes are the bounds above).
        bool apart = false;
        for (int e = 0; e < 3 && !apart; ++e) {
          Eigen::Vector2d const a = q[e], b = q[(e + 1) % 3], other = q[(e + 2) % 3];
          Eigen::Vector2d const nrm(b.y() - a.y(), a.x() - b.x());
          double const side = nrm.dot(other - a);
          if (side == 0) continue;  // degenerate: the bounds decide
          // The box corner farthest towards the triangle's side: if even it is outside, apart.
          double const cx = (nrm.x() * side > 0) ? std::min(sx1, 1e150) : std::max(sx0, -1e150);
          double const cy = (nrm.y() * side > 0) ? std::min(sy1, 1e150) : std::max(sy0, -1e150);
          apart = nrm.dot(Eigen::Vector2d(cx, cy) - a) * side < 0;
        }
        if (apart) continue;
        int const t = j * W + i;
        owner[t] = owner[t] == -1 || owner[t] == chart[f] ? chart[f] : -2;
      }
    if ((f & 1023) == 0 && !tick(0.05 * f / std::max(1, nf), "least-squares texels")) return cancelled("bake: cancelled");
  }
  std::vector<int> index(owner.size(), -1);
  std::vector<int> texel;  // unknown -> texel
  for (size_t t = 0; t < owner.size(); ++t)
    if (owner[t] != -1) {
      index[t] = static_cast<int>(texel.size());
      texel.push_back(static_cast<int>(t));
    }
  int64_t const n = static_cast<int64_t>(texel.size());
  if (n == 0) return Status::ok();

  // 2. The normal equations' data part: faces in blocks whose signal is evaluated in parallel, then
  //    accumulated in face order.
  std::vector<double> A(static_cast<size_t>(n) * kTaps, 0.0);
  std::vector<double> rhs(static_cast<size_t>(n) * C, 0.0);
  double total_weight = 0;
  // Blocks of about kPointsPerBlock points (whole rows of a face; a face may span several blocks),
  // a group of them evaluated at once: memory stays bounded whatever the face sizes.
  constexpr int64_t kPointsPerBlock = 4096;
  std::vector<std::vector<Piece>> block_pieces(1);
  int64_t in_block = 0;
  for (int f = 0; f < nf; ++f) {
    int const L = levels[f];
    bool const lat = on_lattice[f];
    int const rows = lat ? L + 1 : L;
    for (int b = 0; b < rows;) {
      int e = b;
      int64_t count = 0;
      while (e < rows && (count == 0 || in_block + count + rowPoints(L, lat, e) <= kPointsPerBlock)) count += rowPoints(L, lat, e++);
      block_pieces.back().push_back({f, b, e});
      in_block += count;
      b = e;
      if (in_block >= kPointsPerBlock) {
        block_pieces.emplace_back();
        in_block = 0;
      }
    }
  }
  int const blocks = static_cast<int>(block_pieces.size());
  // Blocks evaluated at once: two per thread, at least 4 and at most 8 (the signal's own evaluation
  // of a block is parallel too), in two sets (below), so that the memory in flight (about 0.6 MB
  // per block, 10 MB at most) does not grow with the thread count: the memory estimate
  // (pipeline/memory_estimate.h) does not know it. Small blocks in few slots share the points out
  // evenly between the threads (lion-head at 128² has 165k points) and keep reusing the same
  // memory: against 8 blocks of 8,192 points, lion-head's bake stage at 128² took 0.058–0.064 s
  // instead of 0.062–0.090 s on two threads.
  int const group = std::clamp(2 * resolveThreads(o.threads), 4, 8);
  // Per block, in parallel: the points' signal, then per point its weight, its footprint (the
  // unknowns of its four texels and their bilinear weights, the texels' offsets from the first)
  // and its encoded values; the accumulation that follows only adds, in face order.
  struct Contribution {
    int r[4];       // the unknown of each footprint texel, −1 for a zero bilinear weight
    double fw[4];   // bilinear weights
    double weight;  // the point's quadrature weight
    int8_t di[4], dj[4];  // texel offsets from the first
  };
  // Two sets of `group` blocks: while a side thread adds one set into the normal equations (in face
  // order), the calling thread and the others evaluate the next set.
  int const slots = 2 * group;
  std::vector<std::vector<SurfacePoint>> pts(slots);
  std::vector<Eigen::MatrixXd> vals(slots);
  std::vector<std::vector<Contribution>> contrib(slots);
  std::vector<std::vector<double>> encoded(slots);
  std::vector<char> block_bad(slots);
  int const groups = (blocks + group - 1) / group;
  auto firstSlot = [group](int g) { return (g % 2) * group; };
  auto blocksOf = [group, blocks](int g) { return std::min(group, blocks - g * group); };
  // Evaluates group g's blocks into its slots (on the calling thread and the helpers; progress on
  // the calling thread); false when cancelled.
  auto groupDone = [&](int g, double f) { return 0.05 + 0.45 * std::min(1.0, (g * group + f * blocksOf(g)) / blocks); };
  auto evaluateGroup = [&](int g) {
    auto const progress = [&](double f) { return tick(groupDone(g, f), "least-squares texels"); };
    return parallelFor(blocksOf(g), o.threads, [&](int64_t bi) {
      size_t const slot = static_cast<size_t>(firstSlot(g) + bi);
      auto& ps = pts[slot];
      ps.clear();
      for (Piece const& pc : block_pieces[static_cast<size_t>(g * group + bi)]) {
        if (on_lattice[pc.f]) {
          forEachLatticePoint(levels[pc.f], pc.b0, pc.b1, [&](Eigen::Vector3d const& b) { ps.push_back({pc.f, b}); });
        } else {
          forEachQuadraturePoint(levels[pc.f], pc.b0, pc.b1, [&](double s1, double s2) {
            SurfacePoint sp;
            sp.face = pc.f;
            sp.bary = Eigen::Vector3d(1 - s1 - s2, s1, s2);
            ps.push_back(sp);
          });
        }
      }
      signal.evaluateMany(ps, vals[slot]);
      block_bad[slot] = vals[slot].rows() != static_cast<Eigen::Index>(ps.size()) || vals[slot].cols() != C;
      if (block_bad[slot]) return;
      auto& out = contrib[slot];
      auto& enc = encoded[slot];
      out.resize(ps.size());
      enc.resize(ps.size() * C);
      size_t at = 0;
      while (at < ps.size()) {
        int const f = ps[at].face;
        Eigen::Vector3d const p0 = mesh.V.row(mesh.F(f, 0)), p1 = mesh.V.row(mesh.F(f, 1)), p2 = mesh.V.row(mesh.F(f, 2));
        double const face_area = 0.5 * (p1 - p0).cross(p2 - p0).norm();
        // Centroids: 1/L² of the face each; lattice points: their multiplicity / (3N²).
        double const w = on_lattice[f] ? face_area / (3.0 * levels[f] * levels[f])
                                       : face_area / (static_cast<double>(levels[f]) * levels[f]);
        Eigen::Vector2d const a = mesh.UV.row(mesh.F(f, 0)), b = mesh.UV.row(mesh.F(f, 1)), c = mesh.UV.row(mesh.F(f, 2));
        for (; at < ps.size() && ps[at].face == f; ++at) {
          Eigen::Vector2d const uv = a + ps[at].bary[1] * (b - a) + ps[at].bary[2] * (c - a);
          Footprint const fp = footprint(uv.x(), uv.y(), W, H);
          Contribution& ct = out[at];
          ct.weight = on_lattice[f] ? w * latticeMultiplicity(ps[at].bary) : w;
          for (int q = 0; q < 4; ++q) {
            // Every footprint texel of a face's point is an unknown (step 1); a zero weight adds nothing.
            ct.r[q] = fp.w[q] == 0 ? -1 : index[fp.t[q]];
            ct.fw[q] = fp.w[q];
            ct.di[q] = static_cast<int8_t>(q & 1 ? fp.di : 0);
            ct.dj[q] = static_cast<int8_t>(q & 2 ? fp.dj : 0);
          }
          for (int k = 0; k < C; ++k) {
            double const v = vals[slot](static_cast<Eigen::Index>(at), k);
            enc[at * C + k] = std::isfinite(v) ? encodeChannel(v, encoding, k) : 0.0;
          }
        }
      }
    }, progress);
  };
  // Adds group g's blocks in block order; false when the signal returned a wrong shape.
  auto accumulateGroup = [&](int g) {
    for (int bi = 0; bi < blocksOf(g); ++bi) {
      size_t const slot = static_cast<size_t>(firstSlot(g) + bi);
      if (block_bad[slot]) return false;
      auto const& out = contrib[slot];
      double const* enc = encoded[slot].data();
      for (size_t at = 0; at < out.size(); ++at) {
        Contribution const& ct = out[at];
        total_weight += ct.weight;
        for (int q = 0; q < 4; ++q) {
          int const r = ct.r[q];
          if (r < 0) continue;
          double const wq = ct.weight * ct.fw[q];
          double* row = &A[static_cast<size_t>(r) * kTaps];
          for (int s = 0; s < 4; ++s) {
            if (ct.r[s] < 0) continue;
            row[(ct.dj[s] - ct.dj[q] + 1) * 3 + (ct.di[s] - ct.di[q] + 1)] += wq * ct.fw[s];
          }
          double* b = &rhs[static_cast<size_t>(r) * C];
          for (int k = 0; k < C; ++k) b[k] += wq * enc[at * C + k];
        }
      }
    }
    return true;
  };
  if (!evaluateGroup(0)) return cancelled("bake: cancelled");
  for (int g = 0; g < groups; ++g) {
    bool added = true, evaluated = true;
    if (g + 1 < groups) {
      runBeside([&] { added = accumulateGroup(g); }, [&] { evaluated = evaluateGroup(g + 1); });
    } else {
      added = accumulateGroup(g);
    }
    if (!added) return internalError("least-squares texels: the signal returned a wrong shape");
    if (!evaluated) return cancelled("bake: cancelled");
    // The share shot so far (the shots run a set ahead of the additions).
    if (!tick(groupDone(std::min(g + 1, groups - 1), 1.0), "least-squares texels")) return cancelled("bake: cancelled");
  }

  // 3. Smoothness: second differences of three texels in a row or a column that one chart alone
  //    touches (with smooth_shared also three that several charts all touch: stacked islands,
  //    whose weakly held texels would be free otherwise), weighted by μ times the mean data weight
  //    per unknown.
  double const mu = o.smoothness * total_weight / static_cast<double>(n);
  if (mu > 0) {
    for (int64_t u = 0; u < n; ++u) {
      int const t = texel[u], i = t % W, j = t / W, c = owner[t];
      if (c < 0 && !o.smooth_shared) continue;
      for (int dir = 0; dir < 2; ++dir) {
        int const di = dir == 0 ? 1 : 0, dj = dir == 0 ? 0 : 1;
        if (i - di < 0 || i + di >= W || j - dj < 0 || j + dj >= H) continue;
        int const tm = t - di - dj * W, tp = t + di + dj * W;
        if (owner[tm] != c || owner[tp] != c) continue;
        int const rows[3] = {index[tm], static_cast<int>(u), index[tp]};
        int const off[3] = {-1, 0, 1};
        double const e[3] = {1, -2, 1};
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b)
            A[static_cast<size_t>(rows[a]) * kTaps + tapOf((off[b] - off[a]) * di, (off[b] - off[a]) * dj)] +=
                mu * e[a] * e[b];
      }
    }
  }

  // 4. Conjugate gradients per channel with a Jacobi preconditioner, from the image's values. Three
  //    loops over the unknowns per iteration (the product with pᵀq, the update with rᵀz and rᵀr,
  //    the new direction); every inner product sums fixed blocks of unknowns in order, so the
  //    result is the same whether a loop's blocks run in parallel or in turn.
  int64_t const nblocks = (n + kBlock - 1) / kBlock;
  // Tap s of texel t is texel t + offset[s] (a nonzero coefficient never lies beyond the image).
  std::array<int, kTaps> offset;
  for (int s = 0; s < kTaps; ++s) offset[s] = kDj[s] * W + kDi[s];
  auto rowTimes = [&](int64_t u, std::vector<double> const& x) {
    int const t = texel[u];
    double const* a = &A[static_cast<size_t>(u) * kTaps];
    double sum = 0;
    for (int s = 0; s < kTaps; ++s) {
      if (a[s] == 0) continue;  // also every tap beyond the image's edge or on a texel not solved for
      sum += a[s] * x[index[t + offset[s]]];
    }
    return sum;
  };
  std::vector<double> inv_diag(n);
  for (int64_t u = 0; u < n; ++u) {
    double const d = A[static_cast<size_t>(u) * kTaps + kCentre];
    inv_diag[u] = d > 0 ? 1.0 / d : 0.0;
  }
  // One channel's solve: its vectors, its blocks' partial sums.
  struct Solve {
    std::vector<double> x, r, z, p, q, b;
    std::vector<std::array<double, 3>> partial;
  };
  // Solves channel k into the image; `parallel`: each loop's blocks on the threads (else in turn
  // on this one); tick(f, message), f the channel's share done, false to stop. False when stopped.
  auto solveChannel = [&](int k, Solve& v, bool parallel, auto&& tick_channel) {
    v.x.resize(n), v.r.resize(n), v.z.resize(n), v.p.resize(n), v.q.resize(n), v.b.resize(n);
    v.partial.resize(nblocks);
    auto& x = v.x;
    auto& r = v.r;
    auto& z = v.z;
    auto& p = v.p;
    auto& q = v.q;
    auto& b = v.b;
    auto& partial = v.partial;
    auto total = [&](int which) {
      double s = 0;
      for (auto const& pb : partial) s += pb[which];
      return s;
    };
    // fn(blk, first, end) for every block of unknowns.
    auto forBlocks = [&](auto&& fn) {
      auto one = [&](int64_t blk) { fn(blk, blk * kBlock, std::min(n, (blk + 1) * kBlock)); };
      if (parallel) {
        parallelFor(nblocks, o.threads, one);
      } else {
        for (int64_t blk = 0; blk < nblocks; ++blk) one(blk);
      }
    };
    // y = A·x, and returns xᵀy.
    auto multiply = [&](std::vector<double> const& in, std::vector<double>& y) {
      forBlocks([&](int64_t blk, int64_t first, int64_t end) {
        double s = 0;
        for (int64_t u = first; u < end; ++u) {
          y[u] = rowTimes(u, in);
          s += in[u] * y[u];
        }
        partial[blk] = {s, 0.0, 0.0};
      });
      return total(0);
    };
    // r = b − A·x, z = p = D⁻¹r; rᵀz, rᵀr and bᵀb.
    for (int64_t u = 0; u < n; ++u) {
      x[u] = image.data[static_cast<size_t>(texel[u]) * C + k];
      b[u] = rhs[static_cast<size_t>(u) * C + k];
    }
    forBlocks([&](int64_t blk, int64_t first, int64_t end) {
      double rz = 0, rr = 0, bb = 0;
      for (int64_t u = first; u < end; ++u) {
        bb += b[u] * b[u];
        r[u] = b[u] - rowTimes(u, x);
        z[u] = inv_diag[u] * r[u];
        p[u] = z[u];
        rz += r[u] * z[u];
        rr += r[u] * r[u];
      }
      partial[blk] = {rz, rr, bb};
    });
    double const bnorm = std::sqrt(total(2));
    double rz = total(0), rr = total(1);
    for (int it = 0; it < o.max_iterations && bnorm > 0; ++it) {
      if (std::sqrt(rr) <= o.tolerance * bnorm) break;
      double const pq = multiply(p, q);
      if (!(pq > 0)) break;
      double const alpha = rz / pq;
      forBlocks([&](int64_t blk, int64_t first, int64_t end) {
        double rz_part = 0, rr_part = 0;
        for (int64_t u = first; u < end; ++u) {
          x[u] += alpha * p[u];
          r[u] -= alpha * q[u];
          z[u] = inv_diag[u] * r[u];
          rz_part += r[u] * z[u];
          rr_part += r[u] * r[u];
        }
        partial[blk] = {rz_part, rr_part, 0.0};
      });
      double const rz_next = total(0);
      rr = total(1);
      double const beta = rz_next / rz;
      rz = rz_next;
      forBlocks([&](int64_t, int64_t first, int64_t end) {
        for (int64_t u = first; u < end; ++u) p[u] = z[u] + beta * p[u];
      });
      if ((it & 7) == 0 && !tick_channel(0.5 * it / std::max(1, o.max_iterations), "least-squares texels")) return false;
    }
    for (int64_t u = 0; u < n; ++u) x[u] = std::isfinite(x[u]) ? std::clamp(x[u], 0.0, 1.0) : 0.0;
    if (o.quantize_bits != 0) {
      // 5. Quantization-aware rounding: from each value's nearest level, greedy single-level moves
      //    that lower E(x) = xᵀAx − 2bᵀx (the objective up to a constant); g = Ax − b, and moving
      //    x_u by d changes E by A_uu d² + 2 d g_u.
      double const levels = o.quantize_bits == 8 ? 255.0 : 65535.0;
      for (int64_t u = 0; u < n; ++u) x[u] = quantizeChannel(x[u], o.quantize_bits) / levels;
      multiply(x, q);
      for (int64_t u = 0; u < n; ++u) r[u] = q[u] - b[u];  // g
      for (int sweep = 0; sweep < kQuantizationSweeps; ++sweep) {
        int64_t moved = 0;
        for (int64_t u = 0; u < n; ++u) {
          double const auu = A[static_cast<size_t>(u) * kTaps + kCentre];
          if (!(auu > 0)) continue;
          double best = -1e-15 * auu / (levels * levels), step = 0;
          for (double d : {-1.0 / levels, 1.0 / levels}) {
            double const to = x[u] + d;
            if (to < -1e-12 || to > 1 + 1e-12) continue;
            double const change = auu * d * d + 2 * d * r[u];
            if (change < best) best = change, step = d;
          }
          if (step == 0) continue;
          x[u] = std::round((x[u] + step) * levels) / levels;
          ++moved;
          int const t = texel[u];
          for (int s = 0; s < kTaps; ++s) {
            double const a = A[static_cast<size_t>(u) * kTaps + s];
            if (a == 0) continue;
            r[index[t + offset[s]]] += a * step;  // A symmetric: A_vu = A_uv
          }
        }
        if (moved == 0) break;
        if (!tick_channel(0.5 + 0.5 * (sweep + 1) / kQuantizationSweeps, "least-squares texels: rounding")) return false;
      }
    }
    for (int64_t u = 0; u < n; ++u) image.data[static_cast<size_t>(texel[u]) * C + k] = x[u];
    return true;
  };
  // A small system's channels at once, one per thread, each with its loops in turn (a loop over a
  // few blocks is too short to share out: lion-head at 128² has 15k unknowns, four blocks, and
  // its three channels' solves and rounding took 8.3–8.4 ms this way against 10.0–10.2 ms with
  // each loop on both threads);
  // a larger one's channels one after another, each loop's blocks on the threads, so that one
  // channel's vectors are in memory at a time.
  if (C > 1 && availableThreads(o.threads) > 1 && n <= kChannelsAtOnceMaxUnknowns) {
    std::vector<Solve> solves(static_cast<size_t>(C));
    bool const done = parallelForTicked(
        C, o.threads, {},
        [&](int64_t k, std::function<bool(double)> const& tick_k) {
          // A stopped channel returns early; parallelForTicked then returns false (its ticks do).
          (void)solveChannel(static_cast<int>(k), solves[static_cast<size_t>(k)], false,
                             [&](double f, char const*) { return tick_k(f); });
        },
        [&](double f) { return tick(0.5 + 0.5 * f, "least-squares texels"); });
    if (!done) return cancelled("bake: cancelled");
  } else {
    Solve v;
    for (int k = 0; k < C; ++k) {
      auto tick_channel = [&](double f, char const* message) { return tick(0.5 + 0.5 * (k + f) / C, message); };
      if (!solveChannel(k, v, true, tick_channel)) return cancelled("bake: cancelled");
    }
  }
  if (!tick(1.0, "least-squares texels")) return cancelled("bake: cancelled");
  return Status::ok();
}

}  // namespace sigparam
