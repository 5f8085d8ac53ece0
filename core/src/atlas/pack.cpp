// Horizon packing of rasterized charts; see pack.h for the algorithm.
#include "sigparam/atlas/pack.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace sigparam {
namespace {

// Does the axis-aligned texel square [x, x+1]×[y, y+1] meet triangle abc? (separating axis test)
bool squareMeetsTriangle(double x, double y, Eigen::Vector2d const& a, Eigen::Vector2d const& b,
                         Eigen::Vector2d const& c) {
  Eigen::Vector2d const box[4] = {{x, y}, {x + 1, y}, {x, y + 1}, {x + 1, y + 1}};
  Eigen::Vector2d const tri[3] = {a, b, c};
  for (int e = 0; e < 3; ++e) {
    Eigen::Vector2d const p = tri[e], q = tri[(e + 1) % 3], r = tri[(e + 2) % 3];
    Eigen::Vector2d const n(q.y() - p.y(), p.x() - q.x());  // edge normal
    double const side = n.dot(r - p);
    if (side == 0) continue;  // degenerate triangle edge: no separating axis from it
    bool separated = true;
    for (auto const& v : box) {
      if (n.dot(v - p) * side >= 0) {
        separated = false;
        break;
      }
    }
    if (separated) return false;
  }
  return true;  // the box axes are covered by the bounding-box loop of the caller
}

// A chart's texels at one scale and rotation: the conservative footprint (every texel whose square
// meets a triangle) and that footprint dilated by the gutter, both as runs per row.
struct Run {
  int row, x0, x1;  // texels [x0, x1] of bitmap row `row`
};
struct Footprint {
  int w = 0, h = 0;           // bitmap size (includes the gutter margin on every side)
  std::vector<Run> solid;     // the footprint
  std::vector<Run> dilated;   // the footprint dilated by the gutter (Chebyshev distance)
  int sx0 = 0, sy0 = 0, sx1 = -1, sy1 = -1;  // bounding box of the footprint in the bitmap
  Eigen::Vector2d shift;      // bitmap coordinates = scaled chart coordinates + shift
};

std::vector<Run> runsOf(std::vector<uint8_t> const& bits, int w, int h) {
  std::vector<Run> runs;
  for (int y = 0; y < h; ++y) {
    int x = 0;
    while (x < w) {
      while (x < w && !bits[static_cast<size_t>(y) * w + x]) ++x;
      if (x == w) break;
      int x0 = x;
      while (x < w && bits[static_cast<size_t>(y) * w + x]) ++x;
      runs.push_back({y, x0, x - 1});
    }
  }
  return runs;
}

Footprint rasterize(MatrixX2d const& p, MatrixX3i const& F, int gutter) {
  Footprint fp;
  Eigen::Vector2d mn = p.colwise().minCoeff().transpose();
  Eigen::Vector2d mx = p.colwise().maxCoeff().transpose();
  fp.shift = Eigen::Vector2d(gutter - std::floor(mn.x()), gutter - std::floor(mn.y()));
  fp.w = static_cast<int>(std::floor(mx.x() + fp.shift.x())) + 1 + gutter;
  fp.h = static_cast<int>(std::floor(mx.y() + fp.shift.y())) + 1 + gutter;
  std::vector<uint8_t> solid(static_cast<size_t>(fp.w) * fp.h, 0);
  for (int f = 0; f < F.rows(); ++f) {
    Eigen::Vector2d a = p.row(F(f, 0)).transpose() + fp.shift;
    Eigen::Vector2d b = p.row(F(f, 1)).transpose() + fp.shift;
    Eigen::Vector2d c = p.row(F(f, 2)).transpose() + fp.shift;
    int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
    int x1 = std::min(fp.w - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
    int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
    int y1 = std::min(fp.h - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        uint8_t& s = solid[static_cast<size_t>(y) * fp.w + x];
        if (!s && squareMeetsTriangle(x, y, a, b, c)) s = 1;
      }
    }
  }
  // Separable square dilation by the gutter.
  std::vector<uint8_t> horiz(solid.size(), 0), dil(solid.size(), 0);
  for (int y = 0; y < fp.h; ++y) {
    int last = -1000000;
    for (int x = 0; x < fp.w; ++x) {
      if (solid[static_cast<size_t>(y) * fp.w + x]) last = x;
      if (x - last <= gutter) horiz[static_cast<size_t>(y) * fp.w + x] = 1;
    }
    last = 1000000;
    for (int x = fp.w - 1; x >= 0; --x) {
      if (solid[static_cast<size_t>(y) * fp.w + x]) last = x;
      if (last - x <= gutter) horiz[static_cast<size_t>(y) * fp.w + x] = 1;
    }
  }
  for (int x = 0; x < fp.w; ++x) {
    int last = -1000000;
    for (int y = 0; y < fp.h; ++y) {
      if (horiz[static_cast<size_t>(y) * fp.w + x]) last = y;
      if (y - last <= gutter) dil[static_cast<size_t>(y) * fp.w + x] = 1;
    }
    last = 1000000;
    for (int y = fp.h - 1; y >= 0; --y) {
      if (horiz[static_cast<size_t>(y) * fp.w + x]) last = y;
      if (last - y <= gutter) dil[static_cast<size_t>(y) * fp.w + x] = 1;
    }
  }
  fp.solid = runsOf(solid, fp.w, fp.h);
  fp.dilated = runsOf(dil, fp.w, fp.h);
  fp.sx0 = fp.w;
  fp.sy0 = fp.h;
  for (Run const& r : fp.solid) {
    fp.sx0 = std::min(fp.sx0, r.x0);
    fp.sx1 = std::max(fp.sx1, r.x1);
    fp.sy0 = std::min(fp.sy0, r.row);
    fp.sy1 = std::max(fp.sy1, r.row);
  }
  return fp;
}

// Texture occupancy as one bit per texel, 64 per word.
class Occupancy {
 public:
  Occupancy(int w, int h) : w_(w), h_(h), words_((w + 63) / 64), bits_(static_cast<size_t>(words_) * h, 0) {}
  // Last occupied texel in [x0, x1] of row y, or -1 if all free. Precondition: in range.
  int lastOccupied(int y, int x0, int x1) const {
    uint64_t const* row = &bits_[static_cast<size_t>(y) * words_];
    for (int wi = x1 >> 6; wi >= (x0 >> 6); --wi) {
      uint64_t word = row[wi];
      int const lo = std::max(x0, wi * 64) - wi * 64;
      int const hi = std::min(x1, wi * 64 + 63) - wi * 64;
      uint64_t mask = (hi == 63 ? ~0ull : ((1ull << (hi + 1)) - 1)) & ~((1ull << lo) - 1);
      word &= mask;
      if (word) return wi * 64 + 63 - __builtin_clzll(word);
    }
    return -1;
  }
  void fill(int y, int x0, int x1) {
    uint64_t* row = &bits_[static_cast<size_t>(y) * words_];
    for (int x = x0; x <= x1; ++x) row[x >> 6] |= 1ull << (x & 63);
  }
  int width() const { return w_; }
  int height() const { return h_; }

 private:
  int w_, h_, words_;
  std::vector<uint64_t> bits_;
};

// First position (smallest y, then x) where fp's dilated footprint meets no occupied texel and the
// solid footprint lies inside the texture. Returns false if there is none.
bool firstFit(Occupancy const& occ, Footprint const& fp, int* out_x, int* out_y) {
  int const W = occ.width(), H = occ.height();
  int const xmin = -fp.sx0, xmax = W - 1 - fp.sx1;
  int const ymin = -fp.sy0, ymax = H - 1 - fp.sy1;
  if (xmin > xmax || ymin > ymax) return false;
  size_t const nruns = fp.dilated.size();
  size_t hint = 0;  // the run that blocked last: tested first (it usually blocks again)
  for (int y = ymin; y <= ymax; ++y) {
    int x = xmin;
    while (x <= xmax) {
      bool blocked = false;
      int next = x + 1;
      for (size_t k = 0; k < nruns; ++k) {
        size_t const idx = k == 0 ? hint : (k <= hint ? k - 1 : k);
        Run const& r = fp.dilated[idx];
        int const row = y + r.row;
        if (row < 0 || row >= H) continue;
        int const a = std::max(0, x + r.x0), b = std::min(W - 1, x + r.x1);
        if (a > b) continue;
        int const last = occ.lastOccupied(row, a, b);
        if (last >= 0) {
          blocked = true;
          hint = idx;
          next = std::max(next, last - r.x0 + 1);  // the smallest shift that clears this run
          break;
        }
      }
      if (!blocked) {
        *out_x = x;
        *out_y = y;
        return true;
      }
      x = next;
    }
  }
  return false;
}

MatrixX2d rotate90(MatrixX2d const& uv, int r) {
  MatrixX2d out(uv.rows(), 2);
  for (Eigen::Index i = 0; i < uv.rows(); ++i) {
    double u = uv(i, 0), v = uv(i, 1);
    switch (r & 3) {
      case 0: out(i, 0) = u; out(i, 1) = v; break;
      case 1: out(i, 0) = -v; out(i, 1) = u; break;
      case 2: out(i, 0) = -u; out(i, 1) = -v; break;
      default: out(i, 0) = v; out(i, 1) = -u; break;
    }
  }
  return out;
}

double uvArea(MatrixX2d const& uv, MatrixX3i const& F) {
  double a = 0;
  for (int f = 0; f < F.rows(); ++f) {
    Eigen::Vector2d e1 = (uv.row(F(f, 1)) - uv.row(F(f, 0))).transpose();
    Eigen::Vector2d e2 = (uv.row(F(f, 2)) - uv.row(F(f, 0))).transpose();
    a += 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x());
  }
  return a;
}

struct Attempt {
  bool ok = false;
  std::vector<PackPlacement> placement;
  int used_height = 0;
};

// Places the charts in `order`, each at the rotation whose first fit is lowest (then leftmost).
Attempt tryPack(std::vector<PackChart> const& charts, std::vector<double> const& rel_scale,
                std::vector<int> const& order, double global, PackOptions const& o) {
  Attempt at;
  at.placement.resize(charts.size());
  Occupancy occ(o.width, o.height);
  int const rotations = o.allow_rotation ? 4 : 1;
  for (int c : order) {
    double const s = global * rel_scale[c];
    bool found = false;
    long best_key = 0;
    int best_x = 0, best_y = 0, best_r = 0;
    Footprint best_fp;
    for (int r = 0; r < rotations; ++r) {
      Footprint fp = rasterize(rotate90(charts[c].uv, r) * s, charts[c].F, o.gutter);
      if (fp.solid.empty()) continue;
      int x, y;
      if (!firstFit(occ, fp, &x, &y)) continue;
      long const key = static_cast<long>(y + fp.sy1) * (o.width + 1) + (x + fp.sx1);
      if (!found || key < best_key) {
        found = true;
        best_key = key;
        best_x = x;
        best_y = y;
        best_r = r;
        best_fp = std::move(fp);
      }
    }
    if (!found) return at;
    for (Run const& r : best_fp.solid) occ.fill(best_y + r.row, best_x + r.x0, best_x + r.x1);
    PackPlacement& pl = at.placement[c];
    pl.scale = s;
    pl.rotation = best_r;
    pl.offset = best_fp.shift + Eigen::Vector2d(best_x, best_y);
    at.used_height = std::max(at.used_height, best_y + best_fp.sy1 + 1);
  }
  at.ok = true;
  return at;
}

}  // namespace

Result<PackResult> packCharts(std::vector<PackChart> const& charts, PackOptions const& o,
                              ProgressCallback const& progress) {
  if (charts.empty()) return invalidArgument("pack: no charts");
  if (o.width <= 0 || o.height <= 0 || o.gutter < 0) {
    return invalidArgument("pack: texture size must be positive and gutter non-negative");
  }
  std::vector<double> rel(charts.size());
  double weight_sum = 0;
  for (size_t c = 0; c < charts.size(); ++c) {
    double const a = uvArea(charts[c].uv, charts[c].F);
    if (!(a > 0) || !(charts[c].weight > 0) || !std::isfinite(a)) {
      return invalidArgument("pack: chart " + std::to_string(c) + " has no positive UV area or weight");
    }
    rel[c] = std::sqrt(charts[c].weight / a);  // texel area of chart c = global² · weight
    weight_sum += charts[c].weight;
  }
  // Largest charts first (by weight, then index for determinism).
  std::vector<int> order(charts.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return charts[a].weight > charts[b].weight; });

  double hi = std::sqrt(static_cast<double>(o.width) * o.height / weight_sum);
  double lo = 0;
  Attempt best;
  // Grow lo geometrically from a fraction of hi until something fits, then bisect.
  double g = hi * 0.5;
  int tries = 0;
  int const total_tries = o.search_steps + 2;
  auto tick = [&]() {
    ++tries;
    return report(progress, {"pack", std::min(1.0, static_cast<double>(tries) / total_tries), tries, 0,
                             ""});
  };
  for (int k = 0; k < 30 && !best.ok; ++k, g *= 0.5) {
    if (!tick()) return cancelled("pack: cancelled");
    Attempt a = tryPack(charts, rel, order, g, o);
    if (a.ok) {
      best = std::move(a);
      lo = g;
    } else {
      hi = g;
    }
  }
  if (!best.ok) {
    return resourceExhausted("pack: the charts do not fit into " + std::to_string(o.width) + "x" +
                             std::to_string(o.height) + " texels with gutter " +
                             std::to_string(o.gutter));
  }
  for (int step = 0; step < o.search_steps; ++step) {
    if (!tick()) return cancelled("pack: cancelled");
    double const mid = 0.5 * (lo + hi);
    Attempt a = tryPack(charts, rel, order, mid, o);
    if (a.ok) {
      best = std::move(a);
      lo = mid;
    } else {
      hi = mid;
    }
  }
  PackResult res;
  res.placement = best.placement;
  res.used_height = best.used_height;
  double area = 0;
  for (size_t c = 0; c < charts.size(); ++c) {
    PackPlacement const& pl = best.placement[c];
    MatrixX2d p = rotate90(charts[c].uv, pl.rotation) * pl.scale;
    p.rowwise() += pl.offset.transpose();
    area += uvArea(p, charts[c].F);
    p.col(0) /= o.width;
    p.col(1) /= o.height;
    res.uv.push_back(std::move(p));
  }
  res.utilization = area / (static_cast<double>(o.width) * o.height);
  // Invariant: the footprints of two charts never share a texel.
  std::vector<int> owner(static_cast<size_t>(o.width) * o.height, -1);
  for (size_t c = 0; c < charts.size(); ++c) {
    PackPlacement const& pl = best.placement[c];
    MatrixX2d p = rotate90(charts[c].uv, pl.rotation) * pl.scale;
    Footprint fp = rasterize(p, charts[c].F, 0);
    Eigen::Vector2d const d = pl.offset - fp.shift;
    int const dx = static_cast<int>(std::lround(d.x())), dy = static_cast<int>(std::lround(d.y()));
    for (Run const& r : fp.solid) {
      for (int x = r.x0; x <= r.x1; ++x) {
        int const X = x + dx, Y = r.row + dy;
        if (X < 0 || Y < 0 || X >= o.width || Y >= o.height) {
          return internalError("pack: chart " + std::to_string(c) + " leaves the texture");
        }
        int& ow = owner[static_cast<size_t>(Y) * o.width + X];
        if (ow >= 0 && ow != static_cast<int>(c)) {
          return internalError("pack: charts " + std::to_string(ow) + " and " + std::to_string(c) +
                               " share texel " + std::to_string(X) + "," + std::to_string(Y));
        }
        ow = static_cast<int>(c);
      }
    }
  }
  return res;
}

}  // namespace sigparam
