// A surface signal: n channels evaluated at points (face, barycentric) of the target mesh.
// Implementations are immutable after construction and safe to evaluate from many threads.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace sigparam {

// A point on face `face` with barycentric coordinates (b0, b1, b2), b0+b1+b2 = 1, weights of the
// face's corners 0, 1, 2. Coordinates slightly outside the triangle (extrapolation) are allowed.
struct SurfacePoint {
  int face = 0;
  Eigen::Vector3d bary = Eigen::Vector3d(1.0 / 3, 1.0 / 3, 1.0 / 3);
};

// The indices i − first of points[first, end) in order of face, stable (a counting sort over
// num_faces faces; every face in [0, num_faces)): queries in this order meet the same parts of a
// signal's structures together (a shot signal's hierarchy).
std::vector<int> orderByFace(std::vector<SurfacePoint> const& points, size_t first, size_t end, int num_faces);

// How a signal is encoded into texture channels (docs/FORMAT.md §4).
struct SignalEncoding {
  std::string kind;       // "normal", "color" or "attribute:NAME"
  std::vector<double> lo;  // per channel
  std::vector<double> hi;  // per channel, hi != lo
  // The normalized value c is stored sRGB-encoded (glTF's baseColorTexture transfer function,
  // docs/FORMAT.md §4); false: stored as is (linear).
  bool srgb = false;
};

// Values given at points (face, barycentric) of one particular mesh: a high-resolution mesh's
// vertex attribute, or what its material's texture shows there (signal/texture_signal.h). What
// normal shooting reads at the point it finds. Thread-safe, immutable.
class SurfaceValues {
 public:
  virtual ~SurfaceValues() = default;
  virtual int channels() const = 0;
  virtual void at(int face, Eigen::Vector3d const& bary, double* out) const = 0;
  // Texels of the textures the values are read from per unit of surface area (their area-weighted
  // mean over the faces that read one); 0 when they come from no texture. What decides how finely
  // a bake samples them (BakeOptions::supersample).
  virtual double texelsPerArea() const { return 0; }
};

class Signal {
 public:
  virtual ~Signal() = default;
  // Number of channels n (>= 1).
  virtual int channels() const = 0;
  // Writes channels() values for point p into out.
  virtual void evaluate(SurfacePoint const& p, double* out) const = 0;
  // Evaluates many points: out is points.size() by channels(). Default loops over evaluate().
  virtual void evaluateMany(std::vector<SurfacePoint> const& points, Eigen::MatrixXd& out) const;
  // Default encoding of this signal (kind and lo/hi per docs/FORMAT.md §4).
  virtual SignalEncoding encoding() const = 0;
};

}  // namespace sigparam
