// Horizon packing of rasterized charts; see pack.h for the algorithm.
#include "sigparam/atlas/pack.h"

#include "sigparam/util/parallel.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>

namespace sigparam {
namespace {

// A chart's texels at one scale and rotation: its shape (every texel whose square, widened by `reach`
// on each side, meets a triangle) and that shape dilated by `dilation`, both as runs per row, sorted
// by row then column, each run maximal.
struct Run {
  int row, x0, x1;  // texels [x0, x1] of bitmap row `row`
};
struct Footprint {
  int w = 0, h = 0;           // bitmap size (includes the gutter margin on every side)
  int dilation = 0;
  std::vector<Run> solid;     // the shape
  std::vector<Run> dilated;   // the shape dilated by `dilation` (Chebyshev distance)
  std::vector<int> run_order; // indices into `solid`, longest run first (ties: lower index)
  int sx0 = 0, sy0 = 0, sx1 = -1, sy1 = -1;  // bounding box of the shape in the bitmap
  Eigen::Vector2d shift;      // bitmap coordinates = scaled chart coordinates + shift
};

// Merges intervals [x0, x1] of one row (any order) into maximal runs: overlapping or adjacent
// intervals become one run, as in a bitmap.
void appendMerged(std::vector<std::pair<int, int>>& spans, int row, std::vector<Run>& out) {
  if (spans.empty()) return;
  std::sort(spans.begin(), spans.end());
  int x0 = spans[0].first, x1 = spans[0].second;
  for (size_t i = 1; i < spans.size(); ++i) {
    if (spans[i].first <= x1 + 1) {
      x1 = std::max(x1, spans[i].second);
    } else {
      out.push_back({row, x0, x1});
      x0 = spans[i].first;
      x1 = spans[i].second;
    }
  }
  out.push_back({row, x0, x1});
}

// The x-range of triangle abc within the horizontal slab lo <= y <= hi (closed), or false when the
// triangle misses the slab.
bool slabRange(Eigen::Vector2d const& a, Eigen::Vector2d const& b, Eigen::Vector2d const& c, double lo,
               double hi, double* xmin, double* xmax) {
  double mn = std::numeric_limits<double>::infinity(), mx = -mn;
  Eigen::Vector2d const v[3] = {a, b, c};
  for (int e = 0; e < 3; ++e) {
    Eigen::Vector2d const& p = v[e];
    Eigen::Vector2d const& q = v[(e + 1) % 3];
    double const ylo = std::min(p.y(), q.y()), yhi = std::max(p.y(), q.y());
    if (yhi < lo || ylo > hi) continue;
    if (ylo == yhi) {  // horizontal edge inside the slab
      mn = std::min({mn, p.x(), q.x()});
      mx = std::max({mx, p.x(), q.x()});
      continue;
    }
    for (double y : {std::max(ylo, lo), std::min(yhi, hi)}) {
      double const t = (y - p.y()) / (q.y() - p.y());
      double const x = p.x() + t * (q.x() - p.x());
      mn = std::min(mn, x);
      mx = std::max(mx, x);
    }
  }
  if (!(mn <= mx)) return false;
  *xmin = mn;
  *xmax = mx;
  return true;
}

// What a chart occupies in the texture: its conservative footprint (reach 0) dilated by the gutter
// g; or, with bilinear_gutter and g >= 2, the texels a bilinear lookup inside the chart reads (the
// squares within half a texel of it: reach 0.5) dilated by g − 2, so that no texel is read by
// lookups in two charts and g − 2 more lie between. Footprints g = 2 apart keep 2 to 4 texels
// between two charts' borders (3 on average) where 2 suffice for that; the bilinear rule keeps 2
// on average, so more of a small texture goes to the charts.
struct Shape {
  double reach = 0;
  int dilation = 0;
};
Shape packingShape(PackOptions const& o) {
  return o.bilinear_gutter && o.gutter >= 2 ? Shape{0.5, o.gutter - 2} : Shape{0, o.gutter};
}

Footprint rasterize(MatrixX2d const& p, MatrixX3i const& F, Shape shape) {
  Footprint fp;
  int const g = shape.dilation;
  double const r = shape.reach;
  fp.dilation = g;
  int const margin = g + static_cast<int>(std::ceil(r));
  Eigen::Vector2d mn = p.colwise().minCoeff().transpose();
  Eigen::Vector2d mx = p.colwise().maxCoeff().transpose();
  fp.shift = Eigen::Vector2d(margin - std::floor(mn.x()), margin - std::floor(mn.y()));
  fp.w = static_cast<int>(std::floor(mx.x() + fp.shift.x())) + 1 + margin;
  fp.h = static_cast<int>(std::floor(mx.y() + fp.shift.y())) + 1 + margin;
  // Conservative rasterization row by row: texel (x, y) belongs to the shape when its widened square
  // [x − r, x + 1 + r] × [y − r, y + 1 + r] meets a triangle (touching counts) and x, y lie in the
  // triangle's widened texel bounding box [floor(min − r), floor(max + r)]; a triangle of zero area
  // covers its whole box.
  std::vector<std::vector<std::pair<int, int>>> rows(static_cast<size_t>(fp.h));
  for (int f = 0; f < F.rows(); ++f) {
    Eigen::Vector2d a = p.row(F(f, 0)).transpose() + fp.shift;
    Eigen::Vector2d b = p.row(F(f, 1)).transpose() + fp.shift;
    Eigen::Vector2d c = p.row(F(f, 2)).transpose() + fp.shift;
    int const x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}) - r)));
    int const x1 = std::min(fp.w - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}) + r)));
    int const y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}) - r)));
    int const y1 = std::min(fp.h - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}) + r)));
    bool const flat = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x() == 0;
    for (int y = y0; y <= y1; ++y) {
      int lo = x0, hi = x1;
      if (!flat) {
        double sa, sb;
        if (!slabRange(a, b, c, y - r, y + 1 + r, &sa, &sb)) continue;
        lo = std::max(x0, static_cast<int>(std::ceil(sa - r)) - 1);
        hi = std::min(x1, static_cast<int>(std::floor(sb + r)));
      }
      if (lo <= hi) rows[static_cast<size_t>(y)].emplace_back(lo, hi);
    }
  }
  for (int y = 0; y < fp.h; ++y) appendMerged(rows[static_cast<size_t>(y)], y, fp.solid);
  // Dilation (Chebyshev): each run widened by g, and each row the union of the widened runs of the
  // rows within g of it.
  std::vector<int> solid_begin(static_cast<size_t>(fp.h) + 1, 0);
  for (Run const& r : fp.solid) ++solid_begin[static_cast<size_t>(r.row) + 1];
  for (int y = 0; y < fp.h; ++y) solid_begin[y + 1] += solid_begin[y];
  std::vector<std::pair<int, int>> spans;
  for (int y = 0; y < fp.h; ++y) {
    spans.clear();
    for (int yy = std::max(0, y - g); yy <= std::min(fp.h - 1, y + g); ++yy) {
      for (int k = solid_begin[yy]; k < solid_begin[yy + 1]; ++k) {
        Run const& run = fp.solid[static_cast<size_t>(k)];
        spans.emplace_back(std::max(0, run.x0 - g), std::min(fp.w - 1, run.x1 + g));
      }
    }
    appendMerged(spans, y, fp.dilated);
  }
  fp.run_order.resize(fp.solid.size());
  std::iota(fp.run_order.begin(), fp.run_order.end(), 0);
  std::stable_sort(fp.run_order.begin(), fp.run_order.end(), [&](int r, int q) {
    return fp.solid[static_cast<size_t>(r)].x1 - fp.solid[static_cast<size_t>(r)].x0 >
           fp.solid[static_cast<size_t>(q)].x1 - fp.solid[static_cast<size_t>(q)].x0;
  });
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

// Where a chart's solid shape (its "solid footprint") may still go: the texels whose Chebyshev
// neighbourhood of radius `dilation` holds no occupied texel (the free space eroded; the space outside the
// texture counts as free). A chart's dilated footprint avoids every occupied texel exactly when its
// solid footprint lies inside this set (dilation and erosion by the same square are dual), and
// occupying a solid footprint S removes exactly S dilated by the same square — the chart's dilated
// footprint — from it. Kept as the sorted, disjoint intervals of every row, plus per row the longest
// interval in a max-tree over the rows, so that rows without room for a footprint row are skipped in
// O(log H). The gutters' slivers never appear in it, which keeps the interval lists short.
class Placeable {
 public:
  Placeable(int w, int h) : w_(w), h_(h), rows_(static_cast<size_t>(h), {{0, w - 1}}) {
    leaves_ = 1;
    while (leaves_ < h) leaves_ *= 2;
    tree_.assign(2 * static_cast<size_t>(leaves_), -1);
    for (int y = 0; y < h; ++y) setLongest(y, w);
  }
  // Removes texels [x0, x1] of row y (any range; clipped to the texture).
  void remove(int y, int x0, int x1) {
    if (y < 0 || y >= h_) return;
    x0 = std::max(x0, 0);
    x1 = std::min(x1, w_ - 1);
    if (x0 > x1) return;
    auto& row = rows_[static_cast<size_t>(y)];
    // Intervals [s, e] meeting [x0, x1]: from the last with s <= x1 back to the first with e >= x0.
    auto first = std::lower_bound(row.begin(), row.end(), x0,
                                  [](std::pair<int, int> const& iv, int x) { return iv.second < x; });
    auto last = std::upper_bound(first, row.end(), x1,
                                 [](int x, std::pair<int, int> const& iv) { return x < iv.first; });
    if (first == last) return;
    std::pair<int, int> const left{first->first, x0 - 1}, right{x1 + 1, std::prev(last)->second};
    auto it = row.erase(first, last);
    if (right.first <= right.second) it = row.insert(it, right);
    if (left.first <= left.second) row.insert(it, left);
    int longest = 0;
    for (auto const& [s, e] : row) longest = std::max(longest, e - s + 1);
    setLongest(y, longest);
  }
  std::vector<std::pair<int, int>> const& intervals(int y) const { return rows_[static_cast<size_t>(y)]; }
  // The first row >= y whose longest interval is at least len; h when none.
  int firstRowWithRun(int y, int len) const {
    if (y < 0) y = 0;
    if (y >= h_) return h_;
    size_t i = static_cast<size_t>(leaves_ + y);
    if (tree_[i] >= len) return y;
    while (true) {
      while (i & 1) {  // a right child: up until we are a left child
        i >>= 1;
        if (i == 0) return h_;
      }
      ++i;  // the subtree right of the path
      if (tree_[i] >= len) break;
      if ((i & (i + 1)) == 0) return h_;  // the last node of its level: nothing further right
    }
    while (i < static_cast<size_t>(leaves_)) i = tree_[2 * i] >= len ? 2 * i : 2 * i + 1;
    int const row = static_cast<int>(i) - leaves_;
    return row < h_ ? row : h_;
  }
  int width() const { return w_; }
  int height() const { return h_; }

 private:
  void setLongest(int y, int len) {
    size_t i = static_cast<size_t>(leaves_ + y);
    tree_[i] = len;
    for (i >>= 1; i >= 1; i >>= 1) tree_[i] = std::max(tree_[2 * i], tree_[2 * i + 1]);
  }
  int w_, h_, leaves_ = 1;
  std::vector<std::vector<std::pair<int, int>>> rows_;
  std::vector<int> tree_;  // max-tree over rows of the longest interval (-1 past the last row)
};

// First position (smallest y, then x) where fp's solid footprint lies inside `room` (so its dilated
// footprint meets no occupied texel, and the solid footprint lies inside the texture). Returns false
// if there is none. For each candidate row y the feasible x form a list of intervals: each solid run
// must lie inside one interval [s, e] of its texture row, which allows x in [s − x0, e − x1]; the
// lists are intersected run by run (the longest first, then the one that ruled out the last row)
// until one is empty or all runs are met.
bool firstFit(Placeable const& room, Footprint const& fp, int* out_x, int* out_y) {
  int const W = room.width(), H = room.height();
  int const xmin = -fp.sx0, xmax = W - 1 - fp.sx1;
  int const ymin = -fp.sy0, ymax = H - 1 - fp.sy1;
  if (xmin > xmax || ymin > ymax) return false;
  std::vector<std::pair<int, int>> feas, next;
  size_t const nruns = fp.run_order.size();
  size_t hint = 0;  // position in run_order of the run that ruled out the last candidate row
  Run const& longest = fp.solid[static_cast<size_t>(fp.run_order[0])];
  int const need = longest.x1 - longest.x0 + 1;
  for (int y = ymin; y <= ymax; ++y) {
    int const row = room.firstRowWithRun(y + longest.row, need);
    if (row >= H) return false;
    y = std::max(y, row - longest.row);
    if (y > ymax) return false;
    feas.assign(1, {xmin, xmax});
    for (size_t k = 0; k < nruns && !feas.empty(); ++k) {
      size_t const pos = k == 0 ? hint : (k <= hint ? k - 1 : k);
      Run const& r = fp.solid[static_cast<size_t>(fp.run_order[pos])];
      int const len = r.x1 - r.x0;
      next.clear();
      std::vector<std::pair<int, int>> const& ivs = room.intervals(y + r.row);
      // Intervals whose allowed positions [s − x0, e − x1] can meet feas: from the first with
      // e − x1 >= feas.front().first.
      auto it = std::lower_bound(ivs.begin(), ivs.end(), feas.front().first + r.x1,
                                 [](std::pair<int, int> const& iv, int v) { return iv.second < v; });
      size_t i = 0;
      for (; it != ivs.end(); ++it) {
        auto const& [s, e] = *it;
        int const lo = s - r.x0;
        if (lo > feas.back().second) break;
        if (e - s < len) continue;
        int const hi = e - r.x1;
        while (i < feas.size() && feas[i].second < lo) ++i;
        for (size_t j = i; j < feas.size() && feas[j].first <= hi; ++j) {
          int const a = std::max(lo, feas[j].first), b = std::min(hi, feas[j].second);
          if (a <= b) next.emplace_back(a, b);
        }
        if (i == feas.size()) break;
      }
      feas.swap(next);
      if (feas.empty()) hint = pos;
    }
    if (!feas.empty()) {
      *out_x = feas.front().first;
      *out_y = y;
      return true;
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
  bool cancelled = false;  // tick asked to stop
  std::vector<PackPlacement> placement;
  int used_height = 0;
};

// Places the charts in `order`, each at the rotation whose first fit is lowest (then leftmost).
// tick(f) is called after each chart, f the share of the charts placed.
Attempt tryPack(std::vector<PackChart> const& charts, std::vector<double> const& rel_scale,
                std::vector<int> const& order, double global, PackOptions const& o,
                std::function<bool(double)> const& tick) {
  Attempt at;
  at.placement.resize(charts.size());
  Placeable room(o.width, o.height);
  int const rotations = o.allow_rotation ? 4 : 1;
  size_t placed = 0;
  for (int c : order) {
    if (!tick(static_cast<double>(placed++) / static_cast<double>(order.size()))) {
      at.cancelled = true;
      return at;
    }
    double const s = global * rel_scale[c];
    // The rotations are independent: rasterized and fitted in parallel, chosen in rotation order.
    struct Candidate {
      bool ok = false;
      Footprint fp;
      int x = 0, y = 0;
    };
    std::array<Candidate, 4> cand;
    (void)parallelFor(rotations, o.threads, [&](int64_t r) {
      Candidate& cd = cand[static_cast<size_t>(r)];
      cd.fp = rasterize(rotate90(charts[c].uv, static_cast<int>(r)) * s, charts[c].F, packingShape(o));
      cd.ok = !cd.fp.solid.empty() && firstFit(room, cd.fp, &cd.x, &cd.y);
    });
    bool found = false;
    long best_key = 0;
    int best_x = 0, best_y = 0, best_r = 0;
    Footprint best_fp;
    for (int r = 0; r < rotations; ++r) {
      Candidate& cd = cand[static_cast<size_t>(r)];
      if (!cd.ok) continue;
      long const key = static_cast<long>(cd.y + cd.fp.sy1) * (o.width + 1) + (cd.x + cd.fp.sx1);
      if (!found || key < best_key) {
        found = true;
        best_key = key;
        best_x = cd.x;
        best_y = cd.y;
        best_r = r;
        best_fp = std::move(cd.fp);
      }
    }
    if (!found) return at;
    for (Run const& r : best_fp.dilated) room.remove(best_y + r.row, best_x + r.x0, best_x + r.x1);
    PackPlacement& pl = at.placement[c];
    pl.scale = s;
    pl.rotation = best_r;
    pl.offset = best_fp.shift + Eigen::Vector2d(best_x, best_y);
    at.used_height = std::max(at.used_height, best_y + best_fp.sy1 + 1);
  }
  at.ok = true;
  return at;
}

// Fewer texels per chart than this (the texture's over the chart count): the bisection runs ahead
// rather than the rotations in parallel (packCharts).
constexpr double kAheadTexelsPerChart = 1000;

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
  // Progress: the attempts so far (the usual count is search_steps + 2) and the charts of this one.
  int tries = 0;
  int const total_tries = o.search_steps + 2;
  ProgressTicker ticker(progress, "pack");
  auto tick = [&](double charts_done) {
    return ticker(std::min(1.0, (tries + charts_done) / total_tries),
                  "attempt " + std::to_string(tries + 1));
  };
  for (int k = 0; k < 30 && !best.ok; ++k, g *= 0.5) {
    Attempt a = tryPack(charts, rel, order, g, o, tick);
    ++tries;
    if (a.cancelled) return cancelled("pack: cancelled");
    if (a.ok) {
      best = std::move(a);
      lo = g;
    } else {
      hi = g;
    }
  }
  if (!best.ok) {
    // Every chart takes at least one texel and its gutter on every side.
    int64_t const side = 2 * static_cast<int64_t>(packingShape(o).dilation) + 1;
    int64_t const least = static_cast<int64_t>(charts.size()) * side * side;
    return resourceExhausted("pack: the " + std::to_string(charts.size()) + " charts do not fit into " +
                             std::to_string(o.width) + "x" + std::to_string(o.height) + " texels with gutter " +
                             std::to_string(o.gutter) + " (each takes at least " +
                             std::to_string(side * side) + (side == 1 ? " texel" : " texels") + " with its gutter, " +
                             std::to_string(least) + " in all); a larger size, a smaller gutter or fewer charts would fit");
  }
  // Small charts (a scene of many parts) are too quick to share their four rotations out over the
  // threads. Then the bisection runs one step ahead instead: beside each step's attempt, on another
  // thread, the attempt the next step makes when this one fits. The decisions are those of the
  // steps one after the other, so the result is the same whatever the threads.
  bool const ahead = resolveThreads(o.threads) >= 2 &&
                     static_cast<double>(o.width) * o.height < kAheadTexelsPerChart * static_cast<double>(charts.size());
  PackOptions serial = o;
  serial.threads = 1;
  for (int step = 0; step < o.search_steps;) {
    double const mid = 0.5 * (lo + hi);
    if (ahead && step + 1 < o.search_steps) {
      double const next = 0.5 * (mid + hi);  // the next step's scale when mid fits
      Attempt at[2];
      bool const ran = parallelForTicked(
          2, 2, {}, [&](int64_t i, std::function<bool(double)> const& t) {
            at[i] = tryPack(charts, rel, order, i == 0 ? mid : next, serial,
                            [&](double f) { return t(f); });
          },
          [&](double f) { return tick(std::min(1.0, f)); });
      tries += 1;
      if (!ran || at[0].cancelled || at[1].cancelled) return cancelled("pack: cancelled");
      ++step;
      if (!at[0].ok) {
        hi = mid;
        continue;
      }
      best = std::move(at[0]);
      lo = mid;
      ++step;
      ++tries;
      if (at[1].ok) {
        best = std::move(at[1]);
        lo = next;
      } else {
        hi = next;
      }
      continue;
    }
    Attempt a = tryPack(charts, rel, order, mid, o, tick);
    ++tries;
    ++step;
    if (a.cancelled) return cancelled("pack: cancelled");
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
  // Invariant: the shapes of two charts never share a texel (at gutter >= 2: no texel is read by
  // bilinear lookups in two charts).
  std::vector<int> owner(static_cast<size_t>(o.width) * o.height, -1);
  for (size_t c = 0; c < charts.size(); ++c) {
    PackPlacement const& pl = best.placement[c];
    MatrixX2d p = rotate90(charts[c].uv, pl.rotation) * pl.scale;
    Footprint fp = rasterize(p, charts[c].F, Shape{packingShape(o).reach, 0});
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
