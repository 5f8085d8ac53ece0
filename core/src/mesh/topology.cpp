#include "sigparam/mesh/topology.h"

#include <algorithm>
#include <cstdint>
#include <cstring>

namespace sigparam {
uint64_t weldBits(double v) {
  if (v == 0.0) v = 0.0;  // -0.0 == +0.0
  uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

size_t PositionKeyHash::operator()(PositionKey const& k) const {
  uint64_t h = k.x * 0x9E3779B97F4A7C15ull;
  h ^= k.y + 0x7F4A7C159E3779B9ull + (h << 6) + (h >> 2);
  h ^= k.z + 0x94D049BB133111EBull + (h << 6) + (h >> 2);
  return static_cast<size_t>(h);
}

PositionKey positionKey(double x, double y, double z) {
  return {weldBits(x), weldBits(y), weldBits(z)};
}

std::vector<int> weldByPosition(Mesh const& mesh) {
  int const n = mesh.numVertices();
  std::vector<int> rep(n);
  // Open addressing with linear probing over the vertices' indices: the first (smallest) index of
  // each position is the one stored, and later ones find it.
  size_t cap = 16;
  while (cap < 2 * static_cast<size_t>(n)) cap <<= 1;
  size_t const mask = cap - 1;
  std::vector<int> slot(cap, -1);
  std::vector<PositionKey> key(n);
  PositionKeyHash const hash;
  // The hash's low bits are poor for float32 coordinates (their doubles end in 29 zero bits):
  // mixed (the splitmix64 finalizer) before they index the table.
  auto const index = [&](PositionKey const& k) {
    uint64_t z = hash(k);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<size_t>(z ^ (z >> 31)) & mask;
  };
  for (int v = 0; v < n; ++v) {
    PositionKey const k = positionKey(mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2));
    key[v] = k;
    size_t h = index(k);
    while (slot[h] >= 0 && !(key[slot[h]] == k)) h = (h + 1) & mask;
    if (slot[h] < 0) slot[h] = v;
    rep[v] = slot[h];
  }
  return rep;
}

std::vector<EdgeSide> sortedEdgeSides(Mesh const& mesh, std::vector<int> const& weld) {
  int const nf = mesh.numFaces();
  size_t const n = static_cast<size_t>(nf) * 3;
  auto const pair = [&](int f, int i) {  // side (f, i)'s welded vertices, a ≤ b
    uint32_t a = static_cast<uint32_t>(weld[mesh.F(f, (i + 1) % 3)]);
    uint32_t b = static_cast<uint32_t>(weld[mesh.F(f, (i + 2) % 3)]);
    return a <= b ? std::pair(a, b) : std::pair(b, a);
  };
  uint32_t top = 0;
  for (int f = 0; f < nf; ++f)
    for (int i = 0; i < 3; ++i) top = std::max(top, pair(f, i).first);
  std::vector<EdgeSide> out(n);
  // Representatives far beyond the sides' count, or more sides than 32-bit bucket offsets hold.
  if (static_cast<size_t>(top) >= 4 * n + 1024 || n >= UINT32_MAX) {
    for (int f = 0; f < nf; ++f)
      for (int i = 0; i < 3; ++i) {
        auto const [a, b] = pair(f, i);
        out[3 * static_cast<size_t>(f) + i] = {(static_cast<uint64_t>(a) << 32) | b, f, i};
      }
    std::sort(out.begin(), out.end(), [](EdgeSide const& l, EdgeSide const& r) {
      return l.key != r.key ? l.key < r.key : (l.face != r.face ? l.face < r.face : l.corner < r.corner);
    });
    return out;
  }
  // Counting sort by a, which keeps the (face, corner) order within a bucket, then each bucket (the
  // few sides whose smaller vertex is a) sorted by b, stably: the order of (key, face, corner). One
  // array of sides: on this machine a fresh page costs more than the pass that fills it.
  std::vector<uint32_t> start(static_cast<size_t>(top) + 2, 0);
  for (int f = 0; f < nf; ++f)
    for (int i = 0; i < 3; ++i) ++start[pair(f, i).first + 1];
  for (size_t v = 1; v < start.size(); ++v) start[v] += start[v - 1];
  {
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (int f = 0; f < nf; ++f)
      for (int i = 0; i < 3; ++i) {
        auto const [a, b] = pair(f, i);
        out[fill[a]++] = {(static_cast<uint64_t>(a) << 32) | b, f, i};
      }
  }
  auto const by_key = [](EdgeSide const& l, EdgeSide const& r) { return l.key < r.key; };
  for (size_t v = 0; v + 1 < start.size(); ++v) {
    // Insertion sort: buckets hold about six sides (a vertex's edges to larger vertices, twice);
    // a large fan's bucket is merge sorted.
    if (start[v + 1] - start[v] > 32) {
      std::stable_sort(out.begin() + start[v], out.begin() + start[v + 1], by_key);
      continue;
    }
    for (uint32_t i = start[v] + 1; i < start[v + 1]; ++i) {
      EdgeSide const x = out[i];
      uint32_t j = i;
      for (; j > start[v] && x.key < out[j - 1].key; --j) out[j] = out[j - 1];
      out[j] = x;
    }
  }
  return out;
}

FaceAdjacency faceAdjacency(Mesh const& mesh, std::vector<int> const& weld_in, bool uv_seams) {
  std::vector<int> const weld = weld_in.empty() ? weldByPosition(mesh) : weld_in;
  int const nf = mesh.numFaces();
  FaceAdjacency adj;
  adj.neighbour.assign(nf, {-1, -1, -1});
  adj.neighbour_edge.assign(nf, {-1, -1, -1});

  std::vector<EdgeSide> const he = sortedEdgeSides(mesh, weld);
  bool const use_uv = uv_seams && mesh.hasUV();
  auto sameUv = [&](int fa, int ca, int fb, int cb) {
    // Edge of fa opposite corner ca versus edge of fb opposite cb, matched by welded position.
    int a1 = mesh.F(fa, (ca + 1) % 3), a2 = mesh.F(fa, (ca + 2) % 3);
    int b1 = mesh.F(fb, (cb + 1) % 3), b2 = mesh.F(fb, (cb + 2) % 3);
    if (weld[a1] != weld[b1]) std::swap(b1, b2);
    return mesh.UV.row(a1) == mesh.UV.row(b1) && mesh.UV.row(a2) == mesh.UV.row(b2);
  };
  size_t i = 0;
  while (i < he.size()) {
    size_t j = i;
    while (j < he.size() && he[j].key == he[i].key) ++j;
    size_t const count = j - i;
    if (count == 1) {
      ++adj.boundary_edges;
    } else if (count == 2) {
      EdgeSide const& p = he[i];
      EdgeSide const& q = he[i + 1];
      if (p.face != q.face && (!use_uv || sameUv(p.face, p.corner, q.face, q.corner))) {
        adj.neighbour[p.face][p.corner] = q.face;
        adj.neighbour_edge[p.face][p.corner] = q.corner;
        adj.neighbour[q.face][q.corner] = p.face;
        adj.neighbour_edge[q.face][q.corner] = p.corner;
      } else if (use_uv) {
        adj.boundary_edges += 2;
      }
    } else {
      ++adj.non_manifold_edges;
    }
    i = j;
  }
  return adj;
}

std::vector<int> faceComponents(FaceAdjacency const& adj, int* count) {
  int const nf = static_cast<int>(adj.neighbour.size());
  std::vector<int> label(nf, -1);
  std::vector<int> stack;
  int next = 0;
  for (int s = 0; s < nf; ++s) {
    if (label[s] >= 0) continue;
    label[s] = next;
    stack.push_back(s);
    while (!stack.empty()) {
      int f = stack.back();
      stack.pop_back();
      for (int n : adj.neighbour[f]) {
        if (n >= 0 && label[n] < 0) {
          label[n] = next;
          stack.push_back(n);
        }
      }
    }
    ++next;
  }
  if (count) *count = next;
  return label;
}

}  // namespace sigparam
