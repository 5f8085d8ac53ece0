// preview.png: an orthographic z-buffer rasterizer and three shadings (preview/preview.h).
#include "sigparam/preview/preview.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "sigparam/util/parallel.h"

namespace sigparam {
namespace {

constexpr int kSuper = 2;                // samples per pixel along each axis
constexpr double kBackground = 0.18;     // sRGB-encoded grey of the empty pixels
constexpr double kMargin = 1.04;         // the bounding sphere's radius, enlarged, fills a view

// The camera of one view: an orthonormal frame (right, up, towards the camera) around the centre.
struct Camera {
  Eigen::Vector3d centre, right, up, towards;
  Eigen::Vector3d light;  // the key light of kNormal: above the viewer's left shoulder
  double radius = 1;
  int size = 0;  // samples along each axis (view_size * kSuper)
  Eigen::Vector3d project(Eigen::Vector3d const& p) const {
    Eigen::Vector3d const d = p - centre;
    return {(d.dot(right) / radius + 1) * 0.5 * size, (1 - d.dot(up) / radius) * 0.5 * size, d.dot(towards)};
  }
};

Camera makeCamera(PreviewView const& view, Eigen::Vector3d const& centre, double radius, int size) {
  Camera c;
  c.centre = centre;
  c.radius = radius;
  c.size = size;
  c.towards = view.towards_camera.normalized();
  c.up = (view.up - view.up.dot(c.towards) * c.towards).normalized();
  c.right = c.up.cross(c.towards);
  c.light = (-0.45 * c.right + 0.55 * c.up + 0.70 * c.towards).normalized();
  return c;
}

// Per sample: the nearest face (-1: none) and its barycentrics there.
struct Hits {
  std::vector<int> face;
  std::vector<Eigen::Vector3d> bary;
};

Hits rasterizeView(Mesh const& mesh, Camera const& cam) {
  int const n = cam.size;
  Hits hits;
  hits.face.assign(size_t(n) * n, -1);
  hits.bary.assign(size_t(n) * n, Eigen::Vector3d::Zero());
  std::vector<double> depth(size_t(n) * n, -std::numeric_limits<double>::infinity());
  MatrixX3d projected(mesh.numVertices(), 3);
  for (int v = 0; v < mesh.numVertices(); ++v) projected.row(v) = cam.project(mesh.V.row(v).transpose()).transpose();
  for (int f = 0; f < mesh.numFaces(); ++f) {
    Eigen::Vector3d const a = projected.row(mesh.F(f, 0)), b = projected.row(mesh.F(f, 1)),
                          c = projected.row(mesh.F(f, 2));
    double const area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (!(std::abs(area) > 1e-12)) continue;  // also NaN
    double const x0 = std::min({a.x(), b.x(), c.x()}), x1 = std::max({a.x(), b.x(), c.x()});
    double const y0 = std::min({a.y(), b.y(), c.y()}), y1 = std::max({a.y(), b.y(), c.y()});
    int const i0 = std::max(0, static_cast<int>(std::ceil(x0 - 0.5))), i1 = std::min(n - 1, static_cast<int>(std::floor(x1 - 0.5)));
    int const j0 = std::max(0, static_cast<int>(std::ceil(y0 - 0.5))), j1 = std::min(n - 1, static_cast<int>(std::floor(y1 - 0.5)));
    for (int j = j0; j <= j1; ++j) {
      double const py = j + 0.5;
      for (int i = i0; i <= i1; ++i) {
        double const px = i + 0.5;
        // Barycentrics from the signed sub-areas; inside (or on an edge) when none is negative.
        double const wa = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) / area;
        double const wb = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) / area;
        double const wc = 1 - wa - wb;
        if (wa < 0 || wb < 0 || wc < 0) continue;
        double const z = wa * a.z() + wb * b.z() + wc * c.z();
        size_t const s = size_t(j) * n + i;
        if (z > depth[s]) {  // strictly nearer: the first face in file order wins a tie
          depth[s] = z;
          hits.face[s] = f;
          hits.bary[s] = {wa, wb, wc};
        }
      }
    }
  }
  return hits;
}

Eigen::Vector3d faceNormal(Mesh const& mesh, int f) {
  Eigen::Vector3d const a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
  Eigen::Vector3d const n = (b - a).cross(c - a);
  double const len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

// The linear RGB (or, for kValue, the display value) of one covered sample.
Eigen::Vector3d shade(PreviewSurface const& s, PreviewShading shading, Camera const& cam, int face,
                      Eigen::Vector3d const& bary) {
  double v[4] = {0, 0, 0, 0};
  s.value(face, bary, v);
  switch (shading) {
    case PreviewShading::kNormal: {
      Eigen::Vector3d n(v[0], v[1], v[2]);
      double const len = n.norm();
      n = len > 0 && std::isfinite(len) ? Eigen::Vector3d(n / len) : faceNormal(*s.mesh, face);
      double const i = 0.05 + 0.75 * std::max(0.0, n.dot(cam.light)) + 0.20 * std::max(0.0, n.dot(cam.towards));
      return Eigen::Vector3d::Constant(0.7 * i);
    }
    case PreviewShading::kColor: {
      double const i = 0.55 + 0.45 * std::abs(faceNormal(*s.mesh, face).dot(cam.towards));
      return i * Eigen::Vector3d(std::clamp(v[0], 0.0, 1.0), std::clamp(v[1], 0.0, 1.0), std::clamp(v[2], 0.0, 1.0));
    }
    case PreviewShading::kValue:
      if (s.channels == 1) return Eigen::Vector3d::Constant(std::clamp(v[0], 0.0, 1.0));
      return {std::clamp(v[0], 0.0, 1.0), std::clamp(v[1], 0.0, 1.0), s.channels > 2 ? std::clamp(v[2], 0.0, 1.0) : 0.0};
  }
  return Eigen::Vector3d::Zero();
}

void boundsOf(Mesh const& m, Eigen::Vector3d& lo, Eigen::Vector3d& hi) {
  for (int f = 0; f < m.numFaces(); ++f)
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d const p = m.V.row(m.F(f, k));
      if (!p.allFinite()) continue;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
}

}  // namespace

std::vector<PreviewView> previewViews() {
  return {{{0, 0, 1}, {0, 1, 0}}, {{1, 0, 0}, {0, 1, 0}}, {{1, 1, 1}, {0, 1, 0}}};
}

Result<Image> renderPreview(PreviewSurface const& top, PreviewSurface const& bottom, PreviewShading shading,
                            PreviewOptions const& options) {
  int const size = options.view_size;
  if (size < 16 || size > 2048) return invalidArgument("preview: view_size must be 16..2048");
  for (PreviewSurface const* s : {&top, &bottom}) {
    if (!s->mesh || s->mesh->numFaces() == 0 || !s->value)
      return invalidArgument("preview: a surface without faces or values");
    if (s->channels < 1 || s->channels > 4) return invalidArgument("preview: 1..4 channels");
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  boundsOf(*top.mesh, lo, hi);
  boundsOf(*bottom.mesh, lo, hi);
  if (!(lo.array() <= hi.array()).all()) return invalidArgument("preview: no finite vertex");
  Eigen::Vector3d const centre = 0.5 * (lo + hi);
  double const radius = std::max(0.5 * (hi - lo).norm() * kMargin, 1e-12);

  std::vector<PreviewView> const views = previewViews();
  int const nviews = static_cast<int>(views.size());
  Image out(nviews * size, 2 * size, 3);
  int const n = size * kSuper;
  // One chunk per (row, view): each writes its own block of `out`.
  bool const done = parallelFor(2 * nviews, options.threads, [&](int64_t chunk) {
    int const row = static_cast<int>(chunk / nviews), col = static_cast<int>(chunk % nviews);
    PreviewSurface const& s = row == 0 ? top : bottom;
    Camera const cam = makeCamera(views[col], centre, radius, n);
    Hits const hits = rasterizeView(*s.mesh, cam);
    bool const linear = shading != PreviewShading::kValue;  // kValue holds display values already
    double const background = linear ? srgbDecode(kBackground) : kBackground;
    for (int j = 0; j < size; ++j)
      for (int i = 0; i < size; ++i) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (int dj = 0; dj < kSuper; ++dj)
          for (int di = 0; di < kSuper; ++di) {
            size_t const k = size_t(j * kSuper + dj) * n + (i * kSuper + di);
            sum += hits.face[k] < 0 ? Eigen::Vector3d::Constant(background)
                                    : shade(s, shading, cam, hits.face[k], hits.bary[k]);
          }
        sum /= kSuper * kSuper;
        for (int c = 0; c < 3; ++c) out.at(col * size + i, row * size + j, c) = linear ? srgbEncode(sum[c]) : sum[c];
      }
  }, options.tick);
  if (!done) return cancelled("cancelled");
  return out;
}

}  // namespace sigparam
