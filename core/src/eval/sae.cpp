#include "sigparam/eval/sae.h"

#include <algorithm>
#include <atomic>
#include <array>
#include <functional>
#include <iterator>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "sigparam/eval/atlas_check.h"
#include "sigparam/mesh/tangents.h"
#include "sigparam/mesh/topology.h"
#include "sigparam/util/parallel.h"

namespace sigparam {
namespace {

// splitmix64 (Steele, Lea, Flood 2014; public-domain reference by S. Vigna).
struct SplitMix64 {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }
};

}  // namespace

std::vector<SurfacePoint> samplePointsByArea(Mesh const& mesh, int64_t count, uint64_t seed) {
  int const nf = mesh.numFaces();
  std::vector<double> cdf(nf);
  double acc = 0;
  for (int f = 0; f < nf; ++f) {
    double a = faceArea(mesh, f);
    if (!std::isfinite(a) || a < 0) a = 0;
    acc += a;
    cdf[f] = acc;
  }
  assert(acc > 0);
  SplitMix64 rng{seed};
  std::vector<SurfacePoint> pts(static_cast<size_t>(count));
  for (auto& p : pts) {
    double const r = rng.uniform() * acc;
    // First face whose cumulative area exceeds r (zero-area faces never satisfy it strictly).
    int f = int(std::upper_bound(cdf.begin(), cdf.end(), r) - cdf.begin());
    f = std::min(f, nf - 1);
    while (f > 0 && cdf[f] == cdf[f - 1]) --f;  // cannot land on a zero-area face (defensive)
    double const s = std::sqrt(rng.uniform());
    double const r2 = rng.uniform();
    p.face = f;
    p.bary = Eigen::Vector3d(1.0 - s, s * (1.0 - r2), s * r2);
  }
  return pts;
}

Result<SaeResult> measureSae(Mesh const& result, Image const& texture,
                             SignalEncoding const& encoding, Signal const& truth,
                             SaeOptions const& options, std::function<bool(double)> const& tick) {
  return measureSae(result, std::vector<Image const*>{&texture}, std::vector<int>(size_t(std::max(0, result.numFaces())), 0),
                    encoding, truth, options, tick);
}

Result<SaeResult> measureSae(Mesh const& result, std::vector<Image const*> const& textures,
                             std::vector<int> const& face_texture, SignalEncoding const& encoding,
                             Signal const& truth, SaeOptions const& options,
                             std::function<bool(double)> const& tick) {
  if (options.samples < 1) return invalidArgument("samples: must be >= 1");
  if (result.numFaces() == 0) return invalidArgument("mesh: no faces");
  if (!result.hasUV()) return invalidArgument("mesh: no TEXCOORD_0");
  for (int f = 0; f < result.numFaces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      int const vi = result.F(f, k);
      if (vi < 0 || vi >= result.numVertices()) return invalidArgument("mesh: index out of range");
    }
  }
  double const area = surfaceArea(result);
  if (!(area > 0) || !std::isfinite(area)) return invalidArgument("mesh: zero or non-finite area");
  int const nc = truth.channels();
  if (textures.empty()) return invalidArgument("texture: none given");
  if (face_texture.size() != size_t(result.numFaces()))
    return invalidArgument("texture: " + std::to_string(face_texture.size()) + " face texture indices for " +
                           std::to_string(result.numFaces()) + " faces");
  for (int t : face_texture)
    if (t < 0 || size_t(t) >= textures.size()) return invalidArgument("texture: face texture index out of range");
  int max_channels = 0;
  for (size_t i = 0; i < textures.size(); ++i) {
    Image const* texture = textures[i];
    std::string const name = textures.size() > 1 ? "texture " + std::to_string(i) : std::string("texture");
    if (!texture || texture->width < 1 || texture->height < 1 || texture->channels < 1 ||
        texture->data.size() != size_t(texture->width) * texture->height * texture->channels) {
      return invalidArgument(name + ": empty or inconsistent");
    }
    if (texture->channels < nc) {
      return invalidArgument(name + ": " + std::to_string(texture->channels) + " channels for a signal of " +
                             std::to_string(nc));
    }
    max_channels = std::max(max_channels, texture->channels);
  }
  if (Status s = validateEncoding(encoding, nc); !s) return s;
  if (options.tangent_space) {
    auto const n = result.attributes.find("NORMAL");
    auto const t = result.attributes.find("TANGENT");
    if (nc != 3) return invalidArgument("tangent space: the signal has " + std::to_string(nc) + " channels, not 3");
    if (n == result.attributes.end() || n->second.rows() != result.numVertices() || n->second.cols() != 3 ||
        t == result.attributes.end() || t->second.rows() != result.numVertices() || t->second.cols() != 4)
      return invalidArgument("tangent space: the mesh needs NORMAL (VEC3) and TANGENT (VEC4) on every vertex");
  }
  std::optional<FrameSource> const frames =
      options.tangent_space ? std::optional<FrameSource>(FrameSource(result)) : std::nullopt;

  std::vector<SurfacePoint> const pts = samplePointsByArea(result, options.samples, options.seed);
  int64_t const kChunk = 8192;
  int64_t const num_chunks = (options.samples + kChunk - 1) / kChunk;
  std::vector<double> chunk_sum(num_chunks, 0.0), chunk_max(num_chunks, 0.0);

  // Breakdown: per chunk, squared error and count per band (deterministic order of summation).
  constexpr int kBins = int(std::size(kSaeBandEdges)) + 1;
  constexpr int kBands = 2 * kBins;
  std::vector<std::array<int, 3>> across;  // per face and edge (opposite corner i): neighbour or -1
  if (options.breakdown) {
    // Vertices with the same position and UV are one (a glTF result duplicates vertices per
    // primitive and per normal split too); only a UV seam or a mesh boundary is a chart border.
    across = faceAdjacency(result, uvVertexIds(result)).neighbour;
  }
  bool const keep_samples = options.breakdown || options.per_face;
  std::vector<double> sample_error(keep_samples ? pts.size() : 0);  // squared, per sample
  std::vector<std::array<double, kBands>> band_sum(options.breakdown ? num_chunks : 0);
  std::vector<std::array<int64_t, kBands>> band_count(options.breakdown ? num_chunks : 0);
  auto bandOf = [&](SurfacePoint const& p, double u, double v) {
    Image const& texture = *textures[size_t(face_texture[size_t(p.face)])];
    double const W = texture.width, H = texture.height;
    Eigen::Vector2d const q(u * W, v * H);
    double best = std::numeric_limits<double>::infinity();
    bool border = false;
    for (int i = 0; i < 3; ++i) {
      int const a = result.F(p.face, (i + 1) % 3), b = result.F(p.face, (i + 2) % 3);
      Eigen::Vector2d const pa(result.UV(a, 0) * W, result.UV(a, 1) * H);
      Eigen::Vector2d const pb(result.UV(b, 0) * W, result.UV(b, 1) * H);
      Eigen::Vector2d const d = pb - pa;
      double const len2 = d.squaredNorm();
      double const t = len2 > 0 ? std::clamp((q - pa).dot(d) / len2, 0.0, 1.0) : 0.0;
      double const dist = (pa + t * d - q).norm();
      if (dist < best) {
        best = dist;
        int const other = across[size_t(p.face)][size_t(i)];
        // Faces of different textures (atlases of different materials) meet at a texture border.
        border = other < 0 || face_texture[size_t(other)] != face_texture[size_t(p.face)];
      }
    }
    int bin = 0;
    while (bin < kBins - 1 && !(best < kSaeBandEdges[bin])) ++bin;
    return (border ? kBins : 0) + bin;
  };
  // The truth at a block of kBlockChunks chunks' points first: in order of face, in pieces of
  // kChunk evaluated in parallel (random points would each start the signal's queries cold: a shot
  // signal's hierarchy); the chunks then measure in parallel, their sums in chunk order as before.
  constexpr int64_t kBlockChunks = 32;
  Eigen::MatrixXd block_vals;
  size_t block_begin = 0;
  auto work = [&](int64_t c) {
    size_t const b = size_t(c * kChunk);
    size_t const e = std::min(pts.size(), size_t((c + 1) * kChunk));
    auto const chunk = [&](size_t r) -> SurfacePoint const& { return pts[b + r]; };
    auto const vals = [&](Eigen::Index r, int k) { return block_vals(Eigen::Index(b - block_begin) + r, k); };
    std::vector<double> rec(static_cast<size_t>(max_channels), 0.0);
    std::array<double, kBands> bsum{};
    std::array<int64_t, kBands> bcount{};
    double sum = 0, mx = 0;
    for (size_t r = 0; r < e - b; ++r) {
      SurfacePoint const& p = chunk(r);
      double u = 0, v = 0;
      for (int k = 0; k < 3; ++k) {
        u += p.bary[k] * result.UV(result.F(p.face, k), 0);
        v += p.bary[k] * result.UV(result.F(p.face, k), 1);
      }
      bilinear(*textures[size_t(face_texture[size_t(p.face)])], u, v, rec.data());
      for (int k = 0; k < nc; ++k) rec[size_t(k)] = decodeChannel(rec[size_t(k)], encoding, k);
      if (options.tangent_space) {
        Eigen::Vector3d const n = tangentToObject(renderedFrame(*frames, p.face, p.bary, options.frame),
                                                  Eigen::Vector3d(rec[0], rec[1], rec[2]));
        for (int k = 0; k < 3; ++k) rec[size_t(k)] = n[k];
      }
      double d2 = 0;
      for (int k = 0; k < nc; ++k) {
        double const d = rec[size_t(k)] - vals(Eigen::Index(r), k);
        d2 += d * d;
      }
      if (!std::isfinite(d2)) d2 = std::numeric_limits<double>::infinity();
      sum += d2;
      mx = std::max(mx, std::sqrt(d2));
      if (keep_samples) sample_error[b + r] = d2;
      if (options.breakdown) {
        int const band = bandOf(p, u, v);
        bsum[size_t(band)] += d2;
        ++bcount[size_t(band)];
      }
    }
    chunk_sum[c] = sum;
    chunk_max[c] = mx;
    if (options.breakdown) {
      band_sum[size_t(c)] = bsum;
      band_count[size_t(c)] = bcount;
    }
  };
  for (int64_t c0 = 0; c0 < num_chunks; c0 += kBlockChunks) {
    int64_t const c1 = std::min(num_chunks, c0 + kBlockChunks);
    block_begin = size_t(c0 * kChunk);
    size_t const block_end = std::min(pts.size(), size_t(c1 * kChunk));
    size_t const block_n = block_end - block_begin;
    std::vector<int> const order = orderByFace(pts, block_begin, block_end, result.numFaces());
    block_vals.resize(Eigen::Index(block_n), nc);
    std::atomic<bool> bad_shape{false};
    auto const evaluated = [&](double f) {
      return !tick || tick((double(c0) + 0.5 * f * double(c1 - c0)) / double(num_chunks));
    };
    int64_t const pieces = (int64_t(block_n) + kChunk - 1) / kChunk;
    bool const shot = parallelFor(pieces, options.threads, [&](int64_t piece) {
      size_t const k0 = size_t(piece * kChunk), k1 = std::min(block_n, size_t((piece + 1) * kChunk));
      std::vector<SurfacePoint> sub;
      sub.reserve(k1 - k0);
      for (size_t k = k0; k < k1; ++k) sub.push_back(pts[block_begin + size_t(order[k])]);
      Eigen::MatrixXd v;
      truth.evaluateMany(sub, v);
      if (v.rows() != Eigen::Index(sub.size()) || v.cols() < nc) {
        bad_shape = true;
        return;
      }
      for (size_t k = k0; k < k1; ++k) block_vals.row(order[k]) = v.row(Eigen::Index(k - k0)).head(nc);
    }, evaluated);
    if (!shot) return cancelled("eval: cancelled");
    if (bad_shape) return internalError("eval: the signal returned a wrong shape");
    auto const progress = [&](double f) {
      return !tick || tick((double(c0) + (0.5 + 0.5 * f) * double(c1 - c0)) / double(num_chunks));
    };
    if (!parallelFor(c1 - c0, options.threads, [&](int64_t c) { work(c0 + c); }, progress))
      return cancelled("eval: cancelled");
  }
  SaeResult res;
  double total = 0;
  for (int64_t c = 0; c < num_chunks; ++c) {
    total += chunk_sum[c];
    res.max = std::max(res.max, chunk_max[c]);
  }
  res.samples = options.samples;
  res.rms = std::sqrt(total / double(options.samples));
  if (options.per_face) {
    double const area = surfaceArea(result);
    res.face_error.assign(result.numFaces(), 0.0);
    res.face_samples.assign(result.numFaces(), 0);
    for (size_t i = 0; i < pts.size(); ++i) {
      res.face_error[size_t(pts[i].face)] += sample_error[i] * area / double(options.samples);
      ++res.face_samples[size_t(pts[i].face)];
    }
  }
  if (options.breakdown) {
    for (int band = 0; band < kBands; ++band) {
      double se = 0;
      int64_t count = 0;
      for (int64_t c = 0; c < num_chunks; ++c) {
        se += band_sum[size_t(c)][size_t(band)];
        count += band_count[size_t(c)][size_t(band)];
      }
      int const bin = band % kBins;
      SaeBand b;
      b.border = band >= kBins;
      b.min_distance = bin == 0 ? 0.0 : kSaeBandEdges[bin - 1];
      b.max_distance = bin < kBins - 1 ? kSaeBandEdges[bin] : std::numeric_limits<double>::infinity();
      b.area_fraction = double(count) / double(options.samples);
      b.error_share = total > 0 ? se / total : 0.0;
      b.rms = count > 0 ? std::sqrt(se / double(count)) : 0.0;
      res.bands.push_back(b);
    }
    // Only the largest errors are needed: the worst of the largest fraction, in decreasing order.
    size_t const top = std::min(
        sample_error.size(),
        std::max<size_t>(1, size_t(*std::max_element(std::begin(kSaeWorstFractions), std::end(kSaeWorstFractions)) *
                                   double(sample_error.size()))));
    std::partial_sort(sample_error.begin(), sample_error.begin() + std::ptrdiff_t(top), sample_error.end(),
                      std::greater<>());
    for (double fraction : kSaeWorstFractions) {
      size_t const k = std::max<size_t>(1, size_t(fraction * double(sample_error.size())));
      double worst = 0;
      for (size_t i = 0; i < k; ++i) worst += sample_error[i];
      res.worst_shares.push_back(total > 0 ? worst / total : 0.0);
    }
  }
  return res;
}

}  // namespace sigparam
