// Per-face signal tensors in each face's canonical frame:
//  - H~ (3x3), the integrated outer product of the signal's second derivatives
//    [h_ss, h_st, h_tt] summed over channels (Tewari, Snyder, Sander, Gortler, Hoppe, "Signal-
//    Specialized Parameterization for Piecewise Linear Reconstruction", SGP 2004, §4.1, §4.4);
//  - the piecewise-constant integrated metric tensor IMT = ∫ ∇g^T ∇g dA (2x2) of Sander, Gortler,
//    Snyder, Hoppe, "Signal-Specialized Parametrization" (EGWR 2002);
//  - the canonical edge matrix X and the 3-D area (the geometric IMT of Sander et al. 2001's L2
//    stretch is area * I).
//
// Numerical scheme (paper §4.4, docs/ARCHITECTURE.md "The metric"): each face and its three
// edge neighbours, unfolded into the face's canonical frame, are subdivided `subdivision_levels`
// times 1-to-4; the signal is sampled once per distinct subvertex of the mesh (subvertices on a shared
// edge or vertex are the same surface point and share one sample); for each subface of f a
// least-squares quadratic is fitted per channel to the `fit_points` subvertices nearest the
// subface's centroid (from f and its neighbours; the subfaces of `fit_levels` subdivisions, by
// default the same ones) and its second derivatives give H = Σ_k h_k h_k^T;
// H~(f) = area3D(f) * mean of H over the fitted subfaces. IMT(f) sums, over the subfaces,
// the subface's area times G^T G, G the linear gradient of the samples at its three corners.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "sigparam/mesh/mesh.h"
#include "sigparam/signal/signal.h"
#include "sigparam/util/progress.h"
#include "sigparam/util/status.h"

namespace sigparam {

struct TensorOptions {
  int subdivision_levels = 3;  // default 3: 1-to-4 subdivisions (4^3 = 64 subfaces, 45 subvertices
                               // per face); allowed 1..5
  int fit_points = 15;         // default 15: subvertices per least-squares quadratic; allowed 6..64
  // default 0 (= subdivision_levels, the paper's): the 1-to-4 subdivisions of the face at whose
  // subfaces' centroids the quadratics are fitted, 1..subdivision_levels. H~(f) is the face's
  // area times the mean of H over those 4^fit_levels subfaces; the samples, the IMT and the edge
  // gradients stay those of the finer subdivision_levels. With fit_points near the face's own
  // subvertex count, neighbouring subfaces' fits share most of their points, so a coarser level
  // estimates the same mean with 4^(subdivision_levels - fit_levels) times fewer fits.
  int fit_levels = 0;
  int threads = 1;             // default 1: worker threads, 0 = all hardware threads; the result is
                               // bit-identical for any thread count
  // default 32768: sample points per Signal::evaluateMany call, also the grain at which a cancel
  // is seen while the signal is sampled (262,144 took over a second per batch on a loaded machine)
  int batch_size = 1 << 15;
  // default false: true keeps the sampled values in FaceTensors::samples (a later quadrature on the
  // same lattice then needs no evaluation of its own: bake/lsq_texels.h LsqTexelOptions::lattice)
  bool keep_samples = false;
};

// The signal's values at the subvertices of every face's lattice (TensorOptions::keep_samples):
// N = 2^subdivision_levels segments per edge, subvertex (a, b) of face f at barycentric coordinates
// ((N − a − b) / N, a / N, b / N); a subvertex on a shared edge or vertex is one sample.
struct LatticeSamples {
  int N = 0;
  int channels = 0;
  std::vector<int> sample;     // #F · (N + 1)(N + 2) / 2: per face, per lattice index, its row of values
  std::vector<double> values;  // row-major, #samples by channels
  static int latticeIndex(int N, int a, int b) { return b * (N + 1) - b * (b - 1) / 2 + a; }
  int perFace() const { return (N + 1) * (N + 2) / 2; }
  int numFaces() const { return N > 0 ? static_cast<int>(sample.size()) / perFace() : 0; }
  double const* at(int f, int a, int b) const {
    return &values[static_cast<size_t>(sample[static_cast<size_t>(f) * perFace() + latticeIndex(N, a, b)]) * channels];
  }
};

// Tensors of every face of a mesh (all vectors have #F entries), in the face's canonical frame
// (metric/canonical_frame.h). A degenerate face (zero area, see CanonicalFrame::valid) has zero
// htilde, imt and X.
struct FaceTensors {
  std::vector<Eigen::Matrix3d> htilde;  // H~(f), symmetric PSD, in (signal units / length^2)^2 * area
  std::vector<Eigen::Matrix2d> imt;     // signal IMT(f) = ∫_f ∇g^T ∇g dA summed over channels
  std::vector<Eigen::Matrix2d> X;       // canonical edge matrix [x1-x0 | x2-x0]
  std::vector<double> area;             // 3-D area of f
  // One-sided signal gradients at the edges, for the edge-kink term (metric/energy.h kinkEnergy):
  // edgeGradient(f, k) (channels by 2, canonical frame of f) is the mean gradient ∇g of the subfaces
  // of f with a side on f's edge opposite corner k (the FaceAdjacency convention), each subface's
  // gradient that of the linear interpolant of its three corner samples. Zero for a degenerate face.
  // Stored flat: rows (3f + k)·channels .. + channels of edge_gradient (3·#F·channels by 2).
  Eigen::MatrixX2d edge_gradient;
  int channels = 0;
  std::shared_ptr<LatticeSamples const> samples;  // with TensorOptions::keep_samples
  Eigen::MatrixX2d edgeGradient(int f, int k) const {
    return edge_gradient.middleRows((3 * static_cast<Eigen::Index>(f) + k) * channels, channels);
  }
  bool hasEdgeGradients() const {
    return channels > 0 && edge_gradient.rows() == 3 * static_cast<Eigen::Index>(numFaces()) * channels;
  }
  int numFaces() const { return static_cast<int>(area.size()); }
};

// Computes the tensors of every face of `mesh` for `signal` (signal.evaluateMany is called on
// (face, barycentric) points of this mesh, in batches of options.batch_size).
// Errors: INVALID_ARGUMENT for bad options, out-of-range indices, non-finite positions, or a signal
// that returns non-finite values; CANCELLED when progress returns false (stage "tensors").
Result<FaceTensors> computeFaceTensors(Mesh const& mesh, Signal const& signal,
                                       TensorOptions const& options = {},
                                       ProgressCallback const& progress = {});

// ---------------------------------------------------------------------------------------------
// The building blocks, exposed so that tests and tools can refit the same samples.

// Least-squares quadratic a s^2 + b t^2 + c st + d s + e t + g fitted per channel to k samples.
// positions: k by 2 (s, t); values: k by n. Returns 3 by n: per channel [h_ss, h_st, h_tt] =
// [2a, c, 2b]. The fit is computed in centred, whitened coordinates, so its conditioning does not
// depend on an affine change of the positions and refitting the samples at A x + b gives exactly
// (up to rounding) Q(A^-1) h (the affine rule, metric/affine_rule.h). Samples that determine no
// quadratic (fewer than 6, or all on one conic such as two lines) get the minimum-norm second
// derivatives; collinear samples get zero.
Eigen::Matrix<double, 3, Eigen::Dynamic> fitQuadraticHessians(Eigen::MatrixXd const& positions,
                                                              Eigen::MatrixXd const& values);

// Σ_k h_k h_k^T for a 3 by n matrix of per-channel second derivatives.
Eigen::Matrix3d hessianOuterSum(Eigen::Matrix<double, 3, Eigen::Dynamic> const& h);

// area * Σ_k ∇g_k^T ∇g_k for the linear interpolant of values (3 by n) at the triangle's corners
// (3 by 2 positions, rows are points). The triangle must be non-degenerate.
Eigen::Matrix2d linearGradientImt(Eigen::Matrix<double, 3, 2> const& corners,
                                  Eigen::MatrixXd const& values, double area);

// The sample layout of computeFaceTensors: the distinct surface points sampled and, per face, the
// candidate subvertices in the face's canonical frame with the stencils used for each subface.
// Holds its own copy of the mesh's positions, faces and welded adjacency (the mesh need not outlive
// it). stencil() is const and thread-safe.
class TensorSampling {
 public:
  // Errors as computeFaceTensors (except the signal ones).
  static Result<TensorSampling> build(Mesh const& mesh, TensorOptions const& options = {});

  // The distinct sample points (each surface point once).
  std::vector<SurfacePoint> const& points() const;
  int numSubfaces() const;     // 4^subdivision_levels
  int numFitSubfaces() const;  // 4^fit_levels: the subfaces a quadratic is fitted for
  int numSubvertices() const;  // (N+1)(N+2)/2 per face, N = 2^subdivision_levels
  // Per subface (the order of Stencil::corners): bit k set when one of its sides lies on the
  // face's edge k, the edge opposite corner k.
  std::vector<uint8_t> const& subfaceSides() const;
  // #F · numSubvertices(): face f's subvertex latticeIndex(N, a, b) is sample (index into points())
  // latticeSamples()[f · numSubvertices() + latticeIndex(N, a, b)] (LatticeSamples).
  std::vector<int> const& latticeSamples() const;

  struct Stencil {
    bool valid = false;                     // false for a degenerate face (nothing else filled)
    std::vector<Eigen::Vector2d> position;  // candidates in f's canonical frame: f's own subvertices
                                            // first (numSubvertices()), then each neighbour's
                                            // subvertices that are not on the shared edge
    std::vector<int> sample;                // per candidate: index into points()
    // Per fit subface s (numFitSubfaces(); the subfaces themselves when fit_levels is
    // subdivision_levels), the subvertices of its fit are fit[fit_offset[s] .. fit_offset[s+1])
    // (candidate indices, nearest to fit_centre[s] first, ties: lower index): the fit_points
    // nearest, extended by the next nearest when those determine no quadratic (a sliver face's
    // nearest subvertices lie on two lines).
    std::vector<Eigen::Vector2d> fit_centre;  // per fit subface: its centroid, f's canonical frame
    std::vector<int> fit_offset;  // #fit subfaces + 1
    std::vector<int> fit;
    // Per fit entry: its weights in h = Σ_i weights[i] * value_i ([h_ss, h_st, h_tt] of the
    // least-squares quadratic, per channel).
    std::vector<Eigen::Vector3d> weights;
    // Per fit subface: conditioning of the fit in [0, 1] (affine invariant; < 1e-6: degenerate, the
    // minimum-norm fit is used).
    std::vector<double> conditioning;
    std::vector<std::array<int, 3>> corners;  // per subface, its corners (f's own candidates), CCW
    Eigen::Matrix2d X = Eigen::Matrix2d::Zero();  // canonical edge matrix of f
    double area = 0;                        // 3-D area of f
  };
  // Fills the stencil of face f (reusing out's storage).
  void stencil(int f, Stencil& out) const;

  TensorSampling(TensorSampling&&) noexcept;
  TensorSampling& operator=(TensorSampling&&) noexcept;
  ~TensorSampling();

 private:
  struct Impl;
  explicit TensorSampling(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sigparam
