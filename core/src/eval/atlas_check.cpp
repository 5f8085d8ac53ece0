#include "sigparam/eval/atlas_check.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "sigparam/image/raster.h"
#include "sigparam/mesh/topology.h"
#include "sigparam/util/parallel.h"

namespace sigparam {
namespace {

struct Key {
  std::array<uint64_t, 5> v;
  bool operator==(Key const& o) const { return v == o.v; }
};
struct KeyHash {
  size_t operator()(Key const& k) const {
    uint64_t h = 0x9e3779b97f4a7c15ull;
    for (uint64_t x : k.v) {
      h ^= x + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
      h *= 0xff51afd7ed558ccdull;
    }
    return size_t(h ^ (h >> 33));
  }
};

int findRoot(std::vector<int>& p, int x) {
  while (p[x] != x) {
    p[x] = p[p[x]];
    x = p[x];
  }
  return x;
}

double signedUvArea(Mesh const& m, int f) {
  Eigen::Vector2d const a = m.UV.row(m.F(f, 0)).transpose();
  Eigen::Vector2d const b = m.UV.row(m.F(f, 1)).transpose();
  Eigen::Vector2d const c = m.UV.row(m.F(f, 2)).transpose();
  return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}

}  // namespace

std::vector<int> uvVertexIds(Mesh const& mesh) {
  assert(mesh.hasUV());
  std::unordered_map<Key, int, KeyHash> ids;
  ids.reserve(size_t(mesh.numVertices()) * 2);
  std::vector<int> out(mesh.numVertices());
  for (int v = 0; v < mesh.numVertices(); ++v) {
    Key k{{weldBits(mesh.V(v, 0)), weldBits(mesh.V(v, 1)), weldBits(mesh.V(v, 2)), weldBits(mesh.UV(v, 0)),
           weldBits(mesh.UV(v, 1))}};
    auto [it, inserted] = ids.emplace(k, int(ids.size()));
    out[v] = it->second;
  }
  return out;
}

std::vector<int> uvCharts(Mesh const& mesh, int* num_charts) {
  std::vector<int> const uvid = uvVertexIds(mesh);
  int const nf = mesh.numFaces();
  std::vector<int> parent(nf);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<int> first_face(mesh.numVertices(), -1);  // indexed by UV vertex id
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      int const id = uvid[mesh.F(f, k)];
      if (first_face[id] < 0) {
        first_face[id] = f;
      } else {
        int a = findRoot(parent, f), b = findRoot(parent, first_face[id]);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
      }
    }
  }
  std::vector<int> chart(nf, -1), root_id(nf, -1);
  int count = 0;
  for (int f = 0; f < nf; ++f) {
    int const r = findRoot(parent, f);
    if (root_id[r] < 0) root_id[r] = count++;
    chart[f] = root_id[r];
  }
  if (num_charts) *num_charts = count;
  return chart;
}

AtlasCheck checkAtlas(Mesh const& mesh, int W, int H, AtlasCheckOptions const& options) {
  return std::move(checkAtlasWithProgress(mesh, W, H, options, {})).value();  // never cancelled
}

Result<AtlasCheck> checkAtlasWithProgress(Mesh const& mesh, int W, int H, AtlasCheckOptions const& options,
                                          std::function<bool(double)> const& tick) {
  assert(W >= 1 && H >= 1);
  AtlasCheck res;
  if (!mesh.hasUV() || mesh.numFaces() == 0) {
    res.has_uv = mesh.hasUV();
    return res;
  }
  res.has_uv = true;
  int const nf = mesh.numFaces();
  int const nv = mesh.numVertices();

  // Coordinates of referenced vertices.
  std::vector<char> referenced(nv, 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      assert(mesh.F(f, k) >= 0 && mesh.F(f, k) < nv);
      referenced[mesh.F(f, k)] = 1;
    }
  constexpr double kTol = 1e-6;
  for (int v = 0; v < nv; ++v) {
    if (!referenced[v]) continue;
    if (!mesh.V.row(v).allFinite() || !mesh.UV.row(v).allFinite()) {
      ++res.non_finite;
      continue;
    }
    double const u = mesh.UV(v, 0), w = mesh.UV(v, 1);
    if (u < -kTol || u > 1 + kTol || w < -kTol || w > 1 + kTol) ++res.out_of_range_uvs;
  }

  // Charts and orientation.
  std::vector<int> const uvid = uvVertexIds(mesh);
  std::vector<int> const chart = uvCharts(mesh, &res.charts);
  std::vector<double> area(nf);
  std::vector<char> bad(nf, 0);  // degenerate or non-finite
  struct Vote {
    int64_t pos = 0, neg = 0;
    double pos_area = 0, neg_area = 0;
  };
  std::vector<Vote> votes(res.charts);
  constexpr double kMinArea = 1e-12;
  for (int f = 0; f < nf; ++f) {
    area[f] = signedUvArea(mesh, f);
    if (!std::isfinite(area[f]) || std::abs(area[f]) < kMinArea) {
      bad[f] = 1;
      continue;
    }
    res.utilization += std::abs(area[f]);
    Vote& vt = votes[chart[f]];
    if (area[f] > 0) {
      ++vt.pos;
      vt.pos_area += area[f];
    } else {
      ++vt.neg;
      vt.neg_area -= area[f];
    }
  }
  for (int f = 0; f < nf; ++f) {
    if (bad[f]) {
      ++res.flipped_triangles;
      ++res.degenerate_triangles;
      continue;
    }
    Vote const& vt = votes[chart[f]];
    bool positive_majority;
    if (vt.pos != vt.neg) {
      positive_majority = vt.pos > vt.neg;
    } else {
      positive_majority = vt.pos_area >= vt.neg_area;  // tie in both: negative is the minority
    }
    if ((area[f] > 0) != positive_majority) ++res.flipped_triangles;
  }

  // Stretch (texel-proportional coordinates).
  double sum_a = 0, sum_a_stretch = 0, sum_a_tex = 0;
  for (int f = 0; f < nf; ++f) {
    if (bad[f]) continue;
    Eigen::Vector3d const q0 = mesh.V.row(mesh.F(f, 0)).transpose();
    Eigen::Vector3d const q1 = mesh.V.row(mesh.F(f, 1)).transpose();
    Eigen::Vector3d const q2 = mesh.V.row(mesh.F(f, 2)).transpose();
    if (!q0.allFinite() || !q1.allFinite() || !q2.allFinite()) continue;
    Eigen::Matrix2d T;
    for (int k = 0; k < 2; ++k) {
      double const s = k == 0 ? W : H;
      T(k, 0) = (mesh.UV(mesh.F(f, 1), k) - mesh.UV(mesh.F(f, 0), k)) * s;
      T(k, 1) = (mesh.UV(mesh.F(f, 2), k) - mesh.UV(mesh.F(f, 0), k)) * s;
    }
    Eigen::Matrix<double, 3, 2> Q;
    Q.col(0) = q1 - q0;
    Q.col(1) = q2 - q0;
    double const a3 = 0.5 * Q.col(0).cross(Q.col(1)).norm();
    Eigen::Matrix<double, 3, 2> const J = Q * T.inverse();
    sum_a += a3;
    sum_a_stretch += a3 * J.squaredNorm() / 2;
    sum_a_tex += std::abs(area[f]) * W * H;
  }
  if (sum_a > 0) res.stretch = std::sqrt(sum_a_stretch / sum_a) * std::sqrt(sum_a_tex / sum_a);

  // Texel tests: coverage and overlaps.
  auto overlapPair = [&](int f, int g) {
    if (chart[f] != chart[g]) return true;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        if (uvid[mesh.F(f, a)] == uvid[mesh.F(g, b)]) return false;
    return true;
  };
  size_t const n = size_t(W) * H;
  // 0 uncovered, 1 covered, 2 covered and overlapped.
  std::vector<char> state(n, 0);
  std::vector<int> owner(n, -1);  // first face strictly containing the centre
  // Bands of 128 rows, each visiting the faces whose rows meet it; the extra pairs of all bands are
  // sorted below, so any band count gives the same.
  constexpr int kBandRows = 128;
  int const nbands = (H + kBandRows - 1) / kBandRows;
  std::vector<std::vector<int>> faces_of(static_cast<size_t>(nbands));
  for (int f = 0; f < nf; ++f) {
    double lo = INFINITY, hi = -INFINITY;
    for (int k = 0; k < 3; ++k) {
      double const y = mesh.UV(mesh.F(f, k), 1) * H - 0.5;
      lo = std::min(lo, y);
      hi = std::max(hi, y);
    }
    if (!std::isfinite(lo) || !std::isfinite(hi) || hi < 0 || lo > H - 1) continue;
    int const b0 = std::max(0, static_cast<int>(std::floor(lo)) - 1) / kBandRows;
    int const b1 = std::min(H - 1, static_cast<int>(std::ceil(hi)) + 1) / kBandRows;
    for (int b = b0; b <= b1; ++b) faces_of[static_cast<size_t>(b)].push_back(f);
  }
  // (texel, face): further strict owners that do not overlap the first one (rare: same chart,
  // sharing a UV vertex); all pairs of those texels are checked at the end.
  std::vector<std::vector<std::pair<int, int>>> extra(static_cast<size_t>(nbands));
  auto band = [&](int t) {
    int const row_begin = t * kBandRows;
    int const row_end = std::min(H, row_begin + kBandRows);
    for (int f : faces_of[static_cast<size_t>(t)]) {
      rasterizeFace(mesh, f, W, H, row_begin, row_end, [&](int i, int j, int face, bool strict) {
        size_t const tx = size_t(j) * W + i;
        if (state[tx] == 0) state[tx] = 1;
        if (!strict) return;
        if (owner[tx] < 0) {
          owner[tx] = face;
        } else if (state[tx] != 2) {
          if (overlapPair(owner[tx], face)) {
            state[tx] = 2;
          } else {
            extra[t].push_back({int(tx), face});
          }
        }
      });
    }
  };
  if (!parallelFor(nbands, options.threads, [&](int64_t t) { band(int(t)); }, tick)) {
    return cancelled("atlas check: cancelled");
  }
  std::vector<std::pair<int, int>> all;
  for (auto& e : extra) all.insert(all.end(), e.begin(), e.end());
  std::sort(all.begin(), all.end());
  for (size_t s = 0; s < all.size();) {
    size_t e = s;
    while (e < all.size() && all[e].first == all[s].first) ++e;
    int const tx = all[s].first;
    if (state[tx] != 2) {
      std::vector<int> faces{owner[tx]};
      for (size_t k = s; k < e; ++k) faces.push_back(all[k].second);
      bool hit = false;
      for (size_t a = 0; a < faces.size() && !hit; ++a)
        for (size_t b = a + 1; b < faces.size() && !hit; ++b) hit = overlapPair(faces[a], faces[b]);
      if (hit) state[tx] = 2;
    }
    s = e;
  }
  int64_t ncov = 0;
  for (size_t t = 0; t < n; ++t) {
    ncov += state[t] != 0;
    res.overlapping_texels += state[t] == 2;
  }
  res.coverage = double(ncov) / double(n);
  return res;
}

}  // namespace sigparam
