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

struct Footprint {
  int w = 0, h = 0;                  // bitmap size (includes the gutter margin)
  std::vector<uint8_t> solid;        // w*h undilated footprint
  std::vector<int> top_dilated;      // per column: first row of the dilated footprint, or INT_MAX
  std::vector<int> top_solid, bottom_solid;  // per column: first/last row of the footprint or -1
  Eigen::Vector2d shift;             // texel coords inside the bitmap = scaled coords + shift
};

Footprint rasterize(MatrixX2d const& p, MatrixX3i const& F, int gutter) {
  Footprint fp;
  Eigen::Vector2d mn = p.colwise().minCoeff().transpose();
  Eigen::Vector2d mx = p.colwise().maxCoeff().transpose();
  fp.shift = Eigen::Vector2d(gutter - std::floor(mn.x()), gutter - std::floor(mn.y()));
  fp.w = static_cast<int>(std::floor(mx.x() + fp.shift.x())) + 1 + gutter;
  fp.h = static_cast<int>(std::floor(mx.y() + fp.shift.y())) + 1 + gutter;
  fp.solid.assign(static_cast<size_t>(fp.w) * fp.h, 0);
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
        uint8_t& s = fp.solid[static_cast<size_t>(y) * fp.w + x];
        if (!s && squareMeetsTriangle(x, y, a, b, c)) s = 1;
      }
    }
  }
  fp.top_solid.assign(fp.w, -1);
  fp.bottom_solid.assign(fp.w, -1);
  fp.top_dilated.assign(fp.w, std::numeric_limits<int>::max());
  for (int x = 0; x < fp.w; ++x) {
    for (int y = 0; y < fp.h; ++y) {
      if (fp.solid[static_cast<size_t>(y) * fp.w + x]) {
        if (fp.top_solid[x] < 0) fp.top_solid[x] = y;
        fp.bottom_solid[x] = y;
      }
    }
  }
  // Square dilation by the gutter, reduced to what the horizon test needs: the top row per column.
  for (int x = 0; x < fp.w; ++x) {
    if (fp.top_solid[x] < 0) continue;
    for (int d = std::max(0, x - gutter); d <= std::min(fp.w - 1, x + gutter); ++d) {
      fp.top_dilated[d] = std::min(fp.top_dilated[d], fp.top_solid[x] - gutter);
    }
  }
  return fp;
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

Attempt tryPack(std::vector<PackChart> const& charts, std::vector<double> const& rel_scale,
                std::vector<int> const& order, double global, PackOptions const& o) {
  Attempt at;
  at.placement.resize(charts.size());
  std::vector<int> horizon(o.width, 0);
  int const rotations = o.allow_rotation ? 4 : 1;
  for (int c : order) {
    double const s = global * rel_scale[c];
    long best_score = std::numeric_limits<long>::max();
    long best_waste = std::numeric_limits<long>::max();
    int best_x = 0, best_y = 0, best_r = 0;
    Footprint best_fp;
    for (int r = 0; r < rotations; ++r) {
      MatrixX2d p = rotate90(charts[c].uv, r) * s;
      Footprint fp = rasterize(p, charts[c].F, o.gutter);
      int first = 0, last = fp.w - 1;
      while (first < fp.w && fp.top_solid[first] < 0) ++first;
      while (last >= 0 && fp.top_solid[last] < 0) --last;
      if (first > last) continue;
      if (last - first + 1 > o.width) continue;
      int min_top = fp.h, max_bottom = 0;
      for (int i = first; i <= last; ++i) {
        min_top = std::min(min_top, fp.top_solid[i]);
        max_bottom = std::max(max_bottom, fp.bottom_solid[i]);
      }
      for (int x = -first; x + last < o.width; ++x) {
        int y = -min_top;
        for (int i = 0; i < fp.w; ++i) {
          int const col = x + i;
          if (col < 0 || col >= o.width || fp.top_dilated[i] == std::numeric_limits<int>::max()) {
            continue;
          }
          y = std::max(y, horizon[col] - fp.top_dilated[i]);
        }
        long const score = y + max_bottom + 1;
        if (score > best_score) continue;
        long waste = 0;
        for (int i = first; i <= last; ++i) {
          if (fp.top_solid[i] >= 0) waste += y + fp.top_solid[i] - horizon[x + i];
        }
        if (score < best_score || waste < best_waste) {
          best_score = score;
          best_waste = waste;
          best_x = x;
          best_y = y;
          best_r = r;
          best_fp = fp;
        }
      }
    }
    if (best_score == std::numeric_limits<long>::max() || best_score > o.height) return at;
    for (int i = 0; i < best_fp.w; ++i) {
      int const col = best_x + i;
      if (col >= 0 && col < o.width && best_fp.bottom_solid[i] >= 0) {
        horizon[col] = std::max(horizon[col], best_y + best_fp.bottom_solid[i] + 1);
      }
    }
    PackPlacement& pl = at.placement[c];
    pl.scale = s;
    pl.rotation = best_r;
    pl.offset = best_fp.shift + Eigen::Vector2d(best_x, best_y);
    at.used_height = std::max(at.used_height, static_cast<int>(best_score));
  }
  at.ok = true;
  return at;
}

}  // namespace

Result<PackResult> packCharts(std::vector<PackChart> const& charts, PackOptions const& o) {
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
  for (int k = 0; k < 30 && !best.ok; ++k, g *= 0.5) {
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
  return res;
}

}  // namespace sigparam
