// Internal: the per-vertex values a signal interpolates (docs/FORMAT.md §5), prepared once.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "sigparam/mesh/mesh.h"
#include "sigparam/mesh/normals.h"
#include "sigparam/signal/signal_spec.h"

namespace sigparam::detail {

// Row-major #V by channels table plus the rule for interpolating it.
struct VertexValues {
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> values;
  int channels = 0;
  bool renormalize = false;  // normal: the interpolated vector is renormalized to unit length

  // Precondition: checkSignalSource(spec, mesh, ...) succeeded with `channels`.
  static VertexValues build(Mesh const& mesh, SignalSpec const& spec, int channels) {
    VertexValues vv;
    vv.channels = channels;
    int const nv = mesh.numVertices();
    switch (spec.kind) {
      case SignalKind::kNormal: {
        vv.renormalize = true;
        MatrixX3d n;
        if (mesh.hasAttribute("NORMAL")) {
          n = mesh.attributes.at("NORMAL");
        } else {
          n = angleWeightedVertexNormals(mesh);
        }
        for (int v = 0; v < nv; ++v) {  // each vertex normal renormalized
          double const len = n.row(v).norm();
          if (len > 0) n.row(v) /= len; else n.row(v).setZero();
        }
        vv.values = n;
        break;
      }
      case SignalKind::kColor:
        vv.values = mesh.attributes.at("COLOR_0").leftCols(3);
        break;
      case SignalKind::kAttribute:
        vv.values = mesh.attributes.at(spec.attribute);
        break;
      case SignalKind::kBaseColor:  // never: checkSignalSource refuses the kinds read from materials
      case SignalKind::kEmissive:
      case SignalKind::kOrm:
      case SignalKind::kTexture:
        break;
    }
    return vv;
  }

  // out[c] = Σ_i w_i · values(vertex_i, c), renormalized for normals (zero stays zero).
  void interpolate(int a, int b, int c, double wa, double wb, double wc, double* out) const {
    double const* ra = values.data() + static_cast<Eigen::Index>(a) * channels;
    double const* rb = values.data() + static_cast<Eigen::Index>(b) * channels;
    double const* rc = values.data() + static_cast<Eigen::Index>(c) * channels;
    for (int k = 0; k < channels; ++k) out[k] = wa * ra[k] + wb * rb[k] + wc * rc[k];
    if (renormalize) {
      double s = 0;
      for (int k = 0; k < channels; ++k) s += out[k] * out[k];
      if (s > 0) {
        double const inv = 1.0 / std::sqrt(s);
        for (int k = 0; k < channels; ++k) out[k] *= inv;
      }
    }
  }
};

}  // namespace sigparam::detail
