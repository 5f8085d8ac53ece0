// Small analytic signals and meshes shared by the metric tests.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <random>

#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"

namespace sigparam::testing_metric {

// A signal that is a function of the 3-D surface point p = Σ bary_i V(F(face, i)).
class PositionSignal : public Signal {
 public:
  using Fn = std::function<void(Eigen::Vector3d const&, double*)>;
  PositionSignal(Mesh const& mesh, int channels, Fn fn)
      : mesh_(mesh), channels_(channels), fn_(std::move(fn)) {}
  int channels() const override { return channels_; }
  void evaluate(SurfacePoint const& p, double* out) const override {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i) x += p.bary[i] * mesh_.V.row(mesh_.F(p.face, i)).transpose();
    fn_(x, out);
  }
  SignalEncoding encoding() const override {
    return {"attribute:_TEST", std::vector<double>(channels_, 0.0),
            std::vector<double>(channels_, 1.0)};
  }

 private:
  Mesh const& mesh_;
  int channels_;
  Fn fn_;
};

// Unit square [0,1]^2 in the z = 0 plane, cells x cells, two triangles per cell, UV = (x, y).
inline Mesh unitSquare(int cells) {
  Mesh m;
  int const n = cells + 1;
  m.V.resize(n * n, 3);
  m.UV.resize(n * n, 2);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double const x = static_cast<double>(i) / cells, y = static_cast<double>(j) / cells;
      m.V.row(j * n + i) << x, y, 0.0;
      m.UV.row(j * n + i) << x, y;
    }
  m.F.resize(2 * cells * cells, 3);
  int f = 0;
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i) {
      int const a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

// Jittered planar grid (cells x cells over [0,1]^2, interior vertices moved by up to `jitter` cells,
// diagonals alternating), then rotated rigidly into a tilted plane of 3-D space and translated.
inline Mesh tiltedJitteredPatch(int cells, double jitter, unsigned seed,
                                Eigen::Matrix3d* rotation = nullptr) {
  Mesh m = unitSquare(cells);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  int const n = cells + 1;
  for (int j = 1; j < cells; ++j)
    for (int i = 1; i < cells; ++i) {
      m.V(j * n + i, 0) += u(rng) / cells;
      m.V(j * n + i, 1) += u(rng) / cells;
    }
  // Alternate the diagonal so the triangulation is irregular.
  int f = 0;
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i) {
      int const a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      if ((i * 7 + j * 3) % 3 == 0) {
        m.F.row(f++) << a, b, c;
        m.F.row(f++) << b, d, c;
      } else {
        f += 2;
      }
    }
  Eigen::Matrix3d R;
  R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  if (rotation) *rotation = R;
  Eigen::Vector3d const t(0.3, -1.2, 2.0);
  for (int v = 0; v < m.numVertices(); ++v) m.V.row(v) = (R * m.V.row(v).transpose() + t).transpose();
  return m;
}

}  // namespace sigparam::testing_metric
