// Texture baking with extrapolated gutters. Nearest-source fill: the exact Euclidean feature
// transform of Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled Functions" (2012).
#include "sigparam/bake/bake.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "sigparam/image/raster.h"
#include "sigparam/mesh/topology.h"
#include "sigparam/util/parallel.h"

namespace sigparam {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

double segmentDist2(Vector2d const& p, Vector2d const& a, Vector2d const& b, Vector2d* q) {
  Vector2d const ab = b - a;
  double const l2 = ab.squaredNorm();
  double t = l2 > 0 ? (p - a).dot(ab) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  *q = a + t * ab;
  return (p - *q).squaredNorm();
}

// Squared distance from p to the triangle (a, b, c) of orientation sgn, and the nearest point q.
double triangleDist2(Vector2d const& p, Vector2d const& a, Vector2d const& b, Vector2d const& c,
                     double sgn, Vector2d* q) {
  if (sgn * edgeFunction(b, c, p) >= 0 && sgn * edgeFunction(c, a, p) >= 0 &&
      sgn * edgeFunction(a, b, p) >= 0) {
    *q = p;
    return 0.0;
  }
  Vector2d q0, q1, q2;
  double const d0 = segmentDist2(p, a, b, &q0);
  double const d1 = segmentDist2(p, b, c, &q1);
  double const d2 = segmentDist2(p, c, a, &q2);
  if (d0 <= d1 && d0 <= d2) {
    *q = q0;
    return d0;
  }
  if (d1 <= d2) {
    *q = q1;
    return d1;
  }
  *q = q2;
  return d2;
}

// Whether triangle (a, b, c) meets the open square of half-width 1 about p: whether a bilinear lookup
// inside the triangle reads the texel centred at p (separating axes: the square's two, the edges'
// normals).
bool readsTexel(Vector2d const& p, Vector2d const& a, Vector2d const& b, Vector2d const& c) {
  for (int k = 0; k < 2; ++k) {
    double const lo = std::min({a[k], b[k], c[k]}), hi = std::max({a[k], b[k], c[k]});
    if (hi <= p[k] - 1 || lo >= p[k] + 1) return false;
  }
  Vector2d const v[3] = {a, b, c};
  for (int e = 0; e < 3; ++e) {
    Vector2d const d = v[(e + 1) % 3] - v[e];
    Vector2d const n(-d.y(), d.x());
    double const t0 = n.dot(v[e]), t1 = n.dot(v[(e + 2) % 3]);
    double const lo = std::min(t0, t1), hi = std::max(t0, t1);
    double const centre = n.dot(p), half = std::abs(n.x()) + std::abs(n.y());
    if (hi <= centre - half || lo >= centre + half) return false;
  }
  return true;
}

struct TexelTri {
  Vector2d a, b, c;  // texel-space corners (u * W, v * H)
  double sgn = 0;    // orientation, 0 = skip (degenerate / non-finite)
};

TexelTri texelTriangle(Mesh const& mesh, int f, int W, int H) {
  TexelTri t;
  Vector2d const s(W, H);
  t.a = mesh.UV.row(mesh.F(f, 0)).transpose().cwiseProduct(s);
  t.b = mesh.UV.row(mesh.F(f, 1)).transpose().cwiseProduct(s);
  t.c = mesh.UV.row(mesh.F(f, 2)).transpose().cwiseProduct(s);
  Vector2d const ua = mesh.UV.row(mesh.F(f, 0)).transpose();
  Vector2d const ub = mesh.UV.row(mesh.F(f, 1)).transpose();
  Vector2d const uc = mesh.UV.row(mesh.F(f, 2)).transpose();
  double const area2 = (ub - ua).x() * (uc - ua).y() - (ub - ua).y() * (uc - ua).x();
  if (std::isfinite(area2) && area2 != 0) t.sgn = area2 > 0 ? 1.0 : -1.0;
  return t;
}

}  // namespace

Result<std::vector<int>> nearestSourceTexel(std::vector<char> const& is_source, int W, int H, int threads,
                                            std::function<bool(double)> const& tick) {
  size_t const n = size_t(W) * H;
  assert(is_source.size() == n);
  // Columns, then rows, in blocks of 64 run in parallel: each writes its own texels only.
  constexpr int kBlock = 64;
  // Pass 1: per column, the nearest source row (ties: the upper one).
  std::vector<int> col_src(n, -1);
  auto columns = [&](int64_t blk) {
    for (int i = int(blk) * kBlock; i < std::min(W, int(blk + 1) * kBlock); ++i) {
      int last = -1;
      for (int j = 0; j < H; ++j) {
        if (is_source[size_t(j) * W + i]) last = j;
        col_src[size_t(j) * W + i] = last;
      }
      int next = -1;
      for (int j = H - 1; j >= 0; --j) {
        size_t const t = size_t(j) * W + i;
        if (is_source[t]) next = j;
        int const up = col_src[t];
        if (next >= 0 && (up < 0 || next - j < j - up)) col_src[t] = next;
      }
    }
  };
  auto half = [&tick](double lo) {
    return [&tick, lo](double f) { return !tick || tick(lo + 0.5 * f); };
  };
  if (!parallelFor((W + kBlock - 1) / kBlock, threads, columns, half(0))) {
    return cancelled("bake: cancelled");
  }
  // Pass 2: per row, the lower envelope of the parabolas (x - q)^2 + g(q)^2.
  std::vector<int> out(n, -1);
  double const inf = std::numeric_limits<double>::infinity();
  auto rows = [&](int64_t blk) {
    std::vector<int> v(W);
    std::vector<double> z(size_t(W) + 1);
    std::vector<double> f(W);
    for (int j = int(blk) * kBlock; j < std::min(H, int(blk + 1) * kBlock); ++j) {
      int k = -1;
      for (int q = 0; q < W; ++q) {
        int const r = col_src[size_t(j) * W + q];
        if (r < 0) continue;
        f[q] = double(r - j) * double(r - j);
        if (k < 0) {
          k = 0;
          v[0] = q;
          z[0] = -inf;
          z[1] = inf;
          continue;
        }
        double s;
        while (true) {
          int const p = v[k];
          s = ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * q - 2.0 * p);
          if (s <= z[k] && k > 0) {
            --k;
          } else {
            break;
          }
        }
        if (s <= z[k]) {  // k == 0 and the new parabola dominates everywhere
          v[0] = q;
          z[0] = -inf;
          z[1] = inf;
          continue;
        }
        ++k;
        v[k] = q;
        z[k] = s;
        z[k + 1] = inf;
      }
      if (k < 0) continue;
      int m = 0;
      for (int q = 0; q < W; ++q) {
        while (z[m + 1] < q) ++m;
        int const col = v[m];
        out[size_t(j) * W + q] = col_src[size_t(j) * W + col] * W + col;
      }
    }
  };
  if (!parallelFor((H + kBlock - 1) / kBlock, threads, rows, half(0.5))) {
    return cancelled("bake: cancelled");
  }
  return out;
}

Result<Image> bakeTexture(Mesh const& mesh, Signal const& signal, SignalEncoding const& encoding,
                          TextureBakeOptions const& options, ProgressCallback const& progress) {
  int const W = options.width, H = options.height;
  if (W < 1 || H < 1) return invalidArgument("width/height: must be >= 1");
  if (W > options.max_size || H > options.max_size) {
    return resourceExhausted("width/height: larger than max_size " +
                             std::to_string(options.max_size));
  }
  if (options.gutter < 0) return invalidArgument("gutter: must be >= 0");
  if (options.supersample < 1 || options.supersample > 8) return invalidArgument("supersample: must be in 1..8");
  int const ss = options.supersample;
  // Supersampling: the faces across each face's edges inside its chart (UV seams are borders), where
  // a texel's sub-points that leave its face are looked up.
  FaceAdjacency const uv_adjacency = ss > 1 ? faceAdjacency(mesh, {}, /*uv_seams=*/true) : FaceAdjacency{};
  if (!(options.max_extrapolation >= 0)) return invalidArgument("max_extrapolation: must be >= 0");
  if (mesh.numFaces() == 0) return invalidArgument("mesh: no faces");
  if (!mesh.hasUV()) return invalidArgument("mesh: no TEXCOORD_0");
  int const nc = signal.channels();
  if (Status s = validateEncoding(encoding, nc); !s) return s;
  for (int f = 0; f < mesh.numFaces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      int const vi = mesh.F(f, k);
      if (vi < 0 || vi >= mesh.numVertices()) return invalidArgument("mesh: index out of range");
      if (!mesh.UV.row(vi).allFinite()) return invalidArgument("mesh: non-finite TEXCOORD_0");
    }
  }
  int const threads = std::min(resolveThreads(options.threads), 64);
  auto cancelled_status = [] { return cancelled("bake cancelled"); };
  if (!report(progress, {"bake", 0.0, 0, 0, "rasterizing"})) return cancelled_status();
  ProgressTicker tick(progress, "bake");

  RasterOptions ro;
  ro.threads = threads;
  ro.tick = [&tick](double f) { return tick(0.03 * f, "rasterizing"); };
  Result<Raster> rastered = rasterize(mesh, W, H, ro);
  if (!rastered) return rastered.status();
  Raster const& raster = *rastered;
  size_t const n = size_t(W) * H;

  // Evaluation points, built per chunk from (texel, face) so memory stays ~8 bytes per texel:
  // entries [0, num_covered) are covered texels, the rest extrapolated gutter texels.
  // The texels in tiles of kTile × kTile (row-major within a tile, tiles row-major): a chunk of
  // points is then a compact region whose shots meet the same parts of the signal's hierarchy (in
  // rows of a large image each face has few points per chunk).
  constexpr int kTile = 64;
  auto forEachTexelInTiles = [W, H](auto&& fn) {
    for (int tj = 0; tj < H; tj += kTile)
      for (int ti = 0; ti < W; ti += kTile)
        for (int j = tj; j < std::min(H, tj + kTile); ++j)
          for (int i = ti; i < std::min(W, ti + kTile); ++i) fn(size_t(j) * W + i);
  };
  std::vector<int> texel;  // texel index of each evaluation point
  std::vector<int> face;   // its face
  std::vector<char> is_source(n, 0);
  forEachTexelInTiles([&](size_t t) {
    int const f = raster.face[t];
    if (f < 0) return;
    texel.push_back(int(t));
    face.push_back(f);
    is_source[t] = 1;
  });
  size_t const num_covered = texel.size();
  std::vector<TexelTri> tris(mesh.numFaces());
  for (int f = 0; f < mesh.numFaces(); ++f) tris[f] = texelTriangle(mesh, f, W, H);
  double const M = options.max_extrapolation;
  bool const linear = options.fill == GutterFill::kLinear;
  // The point of evaluation entry e: a covered texel's own point; a gutter texel's point on the face's
  // plane, pulled back toward the nearest point bq of the triangle so that it is at most M times the
  // face's longest 3-D edge away from it.
  auto pointOf = [&](size_t e, Vector3d* nearest) -> SurfacePoint {
    int const t = texel[e], f = face[e];
    int const i = t % W, j = t / W;
    Vector3d b = uvBarycentric(mesh, f, texelCentre(i, j, W, H));
    if (e < num_covered) return {f, b};
    TexelTri const& tr = tris[f];
    Vector2d q;
    triangleDist2(Vector2d(i + 0.5, j + 0.5), tr.a, tr.b, tr.c, tr.sgn, &q);
    Vector3d const bq = uvBarycentric(mesh, f, Vector2d(q.x() / W, q.y() / H));
    Vector3d const p0 = mesh.V.row(mesh.F(f, 0)).transpose();
    Vector3d const p1 = mesh.V.row(mesh.F(f, 1)).transpose();
    Vector3d const p2 = mesh.V.row(mesh.F(f, 2)).transpose();
    Vector3d const offset = (b[0] - bq[0]) * p0 + (b[1] - bq[1]) * p1 + (b[2] - bq[2]) * p2;
    double const limit = M * std::max({(p1 - p0).norm(), (p2 - p1).norm(), (p0 - p2).norm()});
    double const len = offset.norm();
    if (len > limit && std::isfinite(len)) b = bq + (limit / len) * (b - bq);
    if (nearest) *nearest = bq;
    return {f, b};
  };
  // kLinear: the scale β of the copy of face f about bq whose corners are sampled (β ≤ 1 keeps it
  // inside the triangle): its longest edge one texel, so the slope is the signal's next to the
  // border (a copy one texel thick instead, 1/smallest altitude, raised fandisk's SAE at 256 from
  // 0.0027 to 0.0035: the fillets along its creases bend within a triangle) — but at least a
  // quarter of a texel thick, so that a sliver's slope across it is not a difference over a tiny
  // distance.
  auto linearScale = [&](int f) {
    TexelTri const& tr = tris[f];
    double const longest = std::max({(tr.b - tr.a).norm(), (tr.c - tr.b).norm(), (tr.a - tr.c).norm()});
    double const area2 = std::abs(edgeFunction(tr.a, tr.b, tr.c));
    double const min_altitude = longest > 0 ? area2 / longest : 0.0;
    double beta = longest > 1 ? 1 / longest : 1.0;
    if (min_altitude > 0) beta = std::max(beta, 0.25 / min_altitude);
    return std::min(beta, 1.0);
  };

  if (options.fill != GutterFill::kNearest) {
    // Nearest chart triangle of every uncovered texel within radius R (texel units).
    double const R = std::max<double>(options.gutter, std::sqrt(2.0));
    double const R2 = R * R;
    double const kUnread = 1e9;  // added to the key of a triangle that does not read the texel (> R2)
    std::vector<double> best_d2(n, std::numeric_limits<double>::infinity());
    std::vector<int> best_f(n, -1);
    // Bands of 128 rows: each texel is decided by its band only, so any band count gives the same;
    // each band visits the faces whose widened rows meet it, in increasing order.
    constexpr int kBandRows = 128;
    int const nb = (H + kBandRows - 1) / kBandRows;
    std::vector<std::vector<int>> faces_of(static_cast<size_t>(nb));
    for (int f = 0; f < mesh.numFaces(); ++f) {
      TexelTri const& tr = tris[f];
      if (tr.sgn == 0) continue;
      double const ymin = std::min({tr.a.y(), tr.b.y(), tr.c.y()}) - R - 0.5;
      double const ymax = std::max({tr.a.y(), tr.b.y(), tr.c.y()}) + R - 0.5;
      if (ymax < 0 || ymin > H - 1) continue;
      int const b0 = int(std::clamp(std::floor(ymin), 0.0, double(H - 1))) / kBandRows;
      int const b1 = int(std::clamp(std::ceil(ymax), 0.0, double(H - 1))) / kBandRows;
      for (int b = b0; b <= b1; ++b) faces_of[static_cast<size_t>(b)].push_back(f);
    }
    auto band = [&](int bt) {
      int const row_begin = bt * kBandRows;
      int const row_end = std::min(H, row_begin + kBandRows);
      for (int f : faces_of[static_cast<size_t>(bt)]) {
        TexelTri const& tr = tris[f];
        if (tr.sgn == 0) continue;
        double const xmin = std::min({tr.a.x(), tr.b.x(), tr.c.x()}) - R - 0.5;
        double const xmax = std::max({tr.a.x(), tr.b.x(), tr.c.x()}) + R - 0.5;
        double const ymin = std::min({tr.a.y(), tr.b.y(), tr.c.y()}) - R - 0.5;
        double const ymax = std::max({tr.a.y(), tr.b.y(), tr.c.y()}) + R - 0.5;
        if (xmax < 0 || ymax < 0 || xmin > W - 1 || ymin > H - 1) continue;
        int const i0 = int(std::clamp(std::ceil(xmin), 0.0, double(W - 1)));
        int const i1 = int(std::clamp(std::floor(xmax), 0.0, double(W - 1)));
        int const j0 = std::max(int(std::clamp(std::ceil(ymin), 0.0, double(H - 1))), row_begin);
        int const j1 = std::min(int(std::clamp(std::floor(ymax), 0.0, double(H - 1))), row_end - 1);
        for (int j = j0; j <= j1; ++j) {
          for (int i = i0; i <= i1; ++i) {
            size_t const t = size_t(j) * W + i;
            if (raster.face[t] >= 0) continue;
            Vector2d q;
            double const d2 =
                triangleDist2(Vector2d(i + 0.5, j + 0.5), tr.a, tr.b, tr.c, tr.sgn, &q);
            if (d2 > R2) continue;
            // A triangle whose lookups read the texel comes first (the packer keeps every texel
            // read by one chart at most), then the Euclidean nearest; faces in increasing order:
            // ties keep the smaller.
            double const key =
                d2 < 1 || readsTexel(Vector2d(i + 0.5, j + 0.5), tr.a, tr.b, tr.c) ? d2 : d2 + kUnread;
            if (key < best_d2[t]) {
              best_d2[t] = key;
              best_f[t] = f;
            }
          }
        }
      }
    };
    if (!parallelFor(nb, threads, [&](int64_t bt) { band(int(bt)); },
                     [&](double f) { return tick(0.03 + 0.02 * f, "margin triangles"); })) {
      return cancelled_status();
    }
    forEachTexelInTiles([&](size_t t) {
      if (best_f[t] < 0) return;
      texel.push_back(int(t));
      face.push_back(best_f[t]);
      is_source[t] = 1;
    });
  }

  // Evaluate the signal at every point, in chunks of consecutive points (each point's value does not
  // depend on its chunk): a 32nd of the points, at least 2,048 (so that a small texture's few
  // thousand points are still shared out between the threads) and at most 8,192 (larger chunks keep
  // more shots on the same faces together).
  Image img(W, H, nc);
  int64_t const kChunk = std::clamp<int64_t>(static_cast<int64_t>(texel.size()) / 32, 2048, 8192);
  int64_t const num_chunks = (int64_t(texel.size()) + kChunk - 1) / kChunk;
  auto work = [&](int64_t c) {
    size_t const b = size_t(c * kChunk);
    size_t const e = std::min(texel.size(), size_t((c + 1) * kChunk));
    // Per entry: its first row in vals and its combination weights (one row, or three for kLinear's
    // gutter texels: the corners q_k = bq + β(e_k − bq) of the scaled copy, weights λ = bq + (b − bq)/β,
    // the barycentrics of the extrapolated point b with respect to it).
    std::vector<SurfacePoint> chunk;
    chunk.reserve(e - b);
    std::vector<size_t> first(e - b);
    std::vector<Vector3d> weights(e - b, Vector3d(1, 0, 0));
    std::vector<char> three(e - b, 0);
    std::vector<char> box(e - b, 0);  // supersampled: the mean of ss² rows
    for (size_t k = b; k < e; ++k) {
      first[k - b] = chunk.size();
      Vector3d bq = Vector3d::Zero();
      SurfacePoint const p = pointOf(k, &bq);
      if (ss > 1 && k < num_covered) {
        int const t = texel[k], i = t % W, j = t / W;
        for (int sb = 0; sb < ss; ++sb)
          for (int sa = 0; sa < ss; ++sa) {
            Vector2d const uv((i + (sa + 0.5) / ss) / W, (j + (sb + 0.5) / ss) / H);
            // On the texel's face, or on the face across the edge it crossed inside the chart; past
            // a chart border (or a vertex) clamped onto the texel's face, so that a sample never
            // reads beyond the surface the chart covers.
            SurfacePoint sp{p.face, uvBarycentric(mesh, p.face, uv)};
            if (!sp.bary.allFinite()) sp.bary = p.bary;
            if (sp.bary.minCoeff() < 0) {
              bool found = false;
              for (int e = 0; e < 3 && !found; ++e) {
                int const g = uv_adjacency.neighbour[size_t(p.face)][size_t(e)];
                if (g < 0 || sp.bary[e] >= 0) continue;
                Vector3d const bg = uvBarycentric(mesh, g, uv);
                if (bg.allFinite() && bg.minCoeff() >= 0) sp = {g, bg}, found = true;
              }
              if (!found) {
                sp.bary = sp.bary.cwiseMax(0.0);
                sp.bary /= sp.bary.sum();
              }
            }
            chunk.push_back(sp);
          }
        box[k - b] = 1;
        continue;
      }
      if (!linear || k < num_covered) {
        chunk.push_back(p);
        continue;
      }
      double const beta = linearScale(p.face);
      for (int corner_index = 0; corner_index < 3; ++corner_index) {
        Vector3d corner = (1 - beta) * bq;
        corner[corner_index] += beta;
        chunk.push_back({p.face, corner});
      }
      weights[k - b] = bq + (p.bary - bq) / beta;
      three[k - b] = 1;
    }
    Eigen::MatrixXd vals;
    signal.evaluateMany(chunk, vals);
    for (size_t r = 0; r < e - b; ++r) {
      double* dst = &img.data[size_t(texel[b + r]) * nc];
      Eigen::Index const row = Eigen::Index(first[r]);
      for (int ch = 0; ch < nc; ++ch) {
        double v = vals(row, ch);
        if (box[r]) {
          double sum = 0;
          for (int q = 0; q < ss * ss; ++q) sum += vals(row + q, ch);
          v = sum / (ss * ss);
        }
        if (three[r]) {
          Vector3d const& w = weights[r];
          // Σ w_c v_c with Σ w_c = 1, written so that equal corner values are reproduced exactly.
          v = vals(row, ch) + w[1] * (vals(row + 1, ch) - vals(row, ch)) +
              w[2] * (vals(row + 2, ch) - vals(row, ch));
        }
        dst[ch] = encodeChannel(v, encoding, ch);
      }
    }
  };
  bool const ok = parallelFor(num_chunks, threads, work, [&](double fr) {
    return tick(0.05 + 0.9 * fr, "evaluating the signal");
  });
  if (!ok) return cancelled_status();

  // Every other texel copies its nearest filled texel.
  Result<std::vector<int>> src = nearestSourceTexel(is_source, W, H, threads, [&](double f) {
    return tick(0.95 + 0.05 * f, "filling the margin");
  });
  if (!src) return src.status();
  for (size_t t = 0; t < n; ++t) {
    if (is_source[t] || (*src)[t] < 0) continue;
    std::copy_n(&img.data[size_t((*src)[t]) * nc], nc, &img.data[t * nc]);
  }
  if (!report(progress, {"bake", 1.0, 0, 0, "done"})) return cancelled_status();
  return img;
}

}  // namespace sigparam
