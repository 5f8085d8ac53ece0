// Tangent frames (mesh/tangents.h, docs/FORMAT.md §4, §7.1): unit tangents orthogonal to unit
// normals with w = ±1, splits where the handedness changes, no averaging across UV seams, and the
// object → tangent → object round trip through a quantized texture.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "sigparam/image/image.h"
#include "sigparam/mesh/tangents.h"
#include "sigparam/signal/analytic_signal.h"
#include "sigparam/signal/tangent_space_signal.h"

namespace sigparam {
namespace {

// A grid of nx by ny cells over [0, 1]² on the height field z = h·sin(3x)·cos(2y), counter-
// clockwise seen from +z; UV = (x, 1 − y) (v down, so the bitangent points to +y).
Mesh heightField(int nx, int ny, double h) {
  Mesh m;
  m.V.resize((nx + 1) * (ny + 1), 3);
  m.UV.resize((nx + 1) * (ny + 1), 2);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      double const x = double(i) / nx, y = double(j) / ny;
      m.V.row(j * (nx + 1) + i) << x, y, h * std::sin(3 * x) * std::cos(2 * y);
      m.UV.row(j * (nx + 1) + i) << x, 1 - y;
    }
  m.F.resize(2 * nx * ny, 3);
  int f = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      int const v00 = j * (nx + 1) + i, v10 = v00 + 1, v01 = v00 + nx + 1, v11 = v01 + 1;
      m.F.row(f++) << v00, v10, v11;
      m.F.row(f++) << v00, v11, v01;
    }
  m.face_primitive.assign(size_t(m.F.rows()), 0);
  return m;
}

void expectUnitOrthogonalSigned(Mesh const& m) {
  ASSERT_TRUE(m.hasAttribute("NORMAL"));
  ASSERT_TRUE(m.hasAttribute("TANGENT"));
  Eigen::MatrixXd const& n = m.attributes.at("NORMAL");
  Eigen::MatrixXd const& t = m.attributes.at("TANGENT");
  ASSERT_EQ(n.rows(), m.numVertices());
  ASSERT_EQ(t.rows(), m.numVertices());
  ASSERT_EQ(n.cols(), 3);
  ASSERT_EQ(t.cols(), 4);
  for (int v = 0; v < m.numVertices(); ++v) {
    Eigen::Vector3d const nv = n.row(v).transpose();
    Eigen::Vector3d const tv = t.row(v).head<3>().transpose();
    // Unit and orthogonal up to the float32 rounding of the stored frame.
    EXPECT_NEAR(nv.norm(), 1, 2e-7) << v;
    EXPECT_NEAR(tv.norm(), 1, 2e-7) << v;
    EXPECT_NEAR(nv.dot(tv), 0, 2e-7) << v;
    EXPECT_TRUE(t(v, 3) == 1 || t(v, 3) == -1) << v << ": w = " << t(v, 3);
  }
}

TEST(Tangents, UnitOrthogonalToTheNormalWithUnitHandedness) {
  Mesh const m = heightField(12, 9, 0.15);
  Result<Mesh> framed = withTangentFrames(m);
  ASSERT_TRUE(framed) << framed.status().toString();
  expectUnitOrthogonalSigned(*framed);
  EXPECT_EQ(framed->numVertices(), m.numVertices());  // one handedness: no split
  // The tangent follows ∂p/∂u = ∂p/∂x and the bitangent cross(N, T)·w points to −∂p/∂v = +y.
  Eigen::MatrixXd const& n = framed->attributes.at("NORMAL");
  Eigen::MatrixXd const& t = framed->attributes.at("TANGENT");
  for (int v = 0; v < framed->numVertices(); ++v) {
    Eigen::Vector3d const tv = t.row(v).head<3>().transpose();
    Eigen::Vector3d const b = Eigen::Vector3d(n.row(v).transpose()).cross(tv) * t(v, 3);
    EXPECT_GT(tv.x(), 0.8) << v;
    EXPECT_GT(b.y(), 0.8) << v;
    EXPECT_EQ(t(v, 3), 1) << v;
  }
}

TEST(Tangents, TheMeshsOwnNormalIsKeptAndRenormalized) {
  Mesh m = heightField(4, 4, 0.0);
  Eigen::MatrixXd n(m.numVertices(), 3);
  for (int v = 0; v < m.numVertices(); ++v) n.row(v) << 0.6, 0, 0.8 * (1 + v);  // not unit, tilted
  m.attributes["NORMAL"] = n;
  Result<Mesh> framed = withTangentFrames(m);
  ASSERT_TRUE(framed);
  expectUnitOrthogonalSigned(*framed);
  for (int v = 0; v < m.numVertices(); ++v) {
    Eigen::Vector3d const expected = Eigen::Vector3d(n.row(v).transpose()).normalized();
    EXPECT_NEAR((framed->attributes.at("NORMAL").row(v).transpose() - expected).norm(), 0, 2e-7);
  }
}

TEST(Tangents, AVertexSharedByBothHandednessesIsSplit) {
  // The right half of the grid gets mirrored UVs (u → 2·0.5 − u) about the middle column, whose
  // vertices both halves share: their corners on the right need w of the other sign.
  int const nx = 8, ny = 6;
  Mesh m = heightField(nx, ny, 0.2);
  for (int v = 0; v < m.numVertices(); ++v)
    if (m.V(v, 0) > 0.5 + 1e-9) m.UV(v, 0) = 1.0 - m.V(v, 0);
  Result<Mesh> framed = withTangentFrames(m);
  ASSERT_TRUE(framed) << framed.status().toString();
  expectUnitOrthogonalSigned(*framed);
  EXPECT_EQ(framed->numVertices(), m.numVertices() + (ny + 1));  // the middle column, copied once
  ASSERT_EQ(framed->numFaces(), m.numFaces());
  Eigen::MatrixXd const& t = framed->attributes.at("TANGENT");
  for (int f = 0; f < m.numFaces(); ++f) {
    Eigen::Vector3d const c = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))).transpose() / 3;
    double const expected_w = c.x() < 0.5 ? 1 : -1;
    for (int k = 0; k < 3; ++k) {
      int const v = framed->F(f, k);
      EXPECT_EQ(t(v, 3), expected_w) << "face " << f << " corner " << k;
      EXPECT_EQ(framed->V.row(v), m.V.row(m.F(f, k)));
      EXPECT_EQ(framed->UV.row(v), m.UV.row(m.F(f, k)));
      // Mirrored u: the tangent flips to −x on the right.
      EXPECT_GT(expected_w * t(v, 0), 0.8) << "face " << f << " corner " << k;
    }
  }
}

TEST(Tangents, UvSeamsAreNotAveragedAcross) {
  // Two charts of a flat square meeting at x = 0.5 through duplicated vertices (a seam); the right
  // chart's UVs are turned by 90°, so its tangent is ±y while the left one's is +x, also on the
  // seam's copies.
  Mesh m = heightField(2, 2, 0.0);
  Mesh split;
  split.V.resize(m.numFaces() * 3, 3);
  split.UV.resize(m.numFaces() * 3, 2);
  split.F.resize(m.numFaces(), 3);
  for (int f = 0; f < m.numFaces(); ++f)
    for (int k = 0; k < 3; ++k) {
      int const v = m.F(f, k);
      int const out = 3 * f + k;
      split.V.row(out) = m.V.row(v);
      bool const right = (m.V(m.F(f, 0), 0) + m.V(m.F(f, 1), 0) + m.V(m.F(f, 2), 0)) / 3 > 0.5;
      if (right) split.UV.row(out) << 0.5 + m.V(v, 1) * 0.4, 0.2 + m.V(v, 0) * 0.4;  // u ∝ y, v ∝ x
      else split.UV.row(out) = m.UV.row(v);
      split.F(f, k) = out;
    }
  split.face_primitive.assign(size_t(split.numFaces()), 0);
  Result<Mesh> framed = withTangentFrames(split);
  ASSERT_TRUE(framed);
  expectUnitOrthogonalSigned(*framed);
  Eigen::MatrixXd const& t = framed->attributes.at("TANGENT");
  for (int v = 0; v < framed->numVertices(); ++v) {
    int const f = v / 3;
    bool const right = (split.V(split.F(f, 0), 0) + split.V(split.F(f, 1), 0) + split.V(split.F(f, 2), 0)) / 3 > 0.5;
    if (right) EXPECT_NEAR(std::abs(t(v, 1)), 1, 2e-7) << v;
    else EXPECT_NEAR(t(v, 0), 1, 2e-7) << v;
  }
}

TEST(Tangents, ObjectToTangentToObjectIsExactAndTheRenderedFrameIsOrthonormalOnAPlane) {
  Mesh m = heightField(6, 6, 0.0);
  Result<Mesh> framed = withTangentFrames(m);
  ASSERT_TRUE(framed);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 200; ++i) {
    Eigen::Vector3d bary(std::abs(u(rng)), std::abs(u(rng)), std::abs(u(rng)));
    bary /= bary.sum();
    Eigen::Matrix3d const frame = renderedFrame(*framed, i % framed->numFaces(), bary);
    EXPECT_NEAR((frame.transpose() * frame - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
    Eigen::Vector3d const n = Eigen::Vector3d(u(rng), u(rng), 1).normalized();
    Eigen::Vector3d const m_t = objectToTangent(frame, n);
    EXPECT_NEAR(m_t.norm(), 1, 1e-12);
    EXPECT_NEAR((tangentToObject(frame, m_t) - n).norm(), 0, 1e-12);
  }
}

// On a flat plane with an analytic normal field, under each of the packer's eight UV layouts (90°
// turns, mirrored or not): the normal stored in tangent space, quantized as a PNG stores it, decoded
// and brought back to object space, is within half a quantization step per channel of the truth.
TEST(Tangents, TheQuantizedTangentSpaceRoundTripIsWithinHalfAStepPerChannel) {
  auto field = [](Eigen::Vector3d const& p, double* out) {
    Eigen::Vector3d const n = Eigen::Vector3d(0.7 * std::sin(4 * p.x() + 1), 0.5 * std::cos(3 * p.y()), 1).normalized();
    for (int k = 0; k < 3; ++k) out[k] = n[k];
  };
  SignalEncoding const enc{"normal", {-1, -1, -1}, {1, 1, 1}};
  for (int layout = 0; layout < 8; ++layout) {
    Mesh m = heightField(5, 4, 0.0);
    for (int v = 0; v < m.numVertices(); ++v) {
      Eigen::Vector2d uv = m.UV.row(v).transpose() - Eigen::Vector2d(0.5, 0.5);
      for (int r = 0; r < layout % 4; ++r) uv = Eigen::Vector2d(-uv.y(), uv.x());
      if (layout >= 4) uv.x() = -uv.x();
      m.UV.row(v) = (uv * 0.8 + Eigen::Vector2d(0.5, 0.5)).transpose();
    }
    Result<Mesh> framed = withTangentFrames(m);
    ASSERT_TRUE(framed);
    AnalyticSignal const object(*framed, 3, field, enc);
    std::unique_ptr<Signal> const tangent = makeTangentSpaceSignal(object, *framed);
    std::mt19937_64 rng(11 + layout);
    std::uniform_real_distribution<double> u(0, 1);
    for (int bits : {8, 16}) {
      double const half_step = 0.5 * 2.0 / ((1 << bits) - 1);  // in signal units (lo −1, hi 1)
      double worst = 0;
      for (int i = 0; i < 2000; ++i) {
        Eigen::Vector3d bary(u(rng), u(rng), u(rng));
        bary /= bary.sum();
        SurfacePoint const p{i % framed->numFaces(), bary};
        double truth[3], stored[3];
        object.evaluate(p, truth);
        tangent->evaluate(p, stored);
        Eigen::Vector3d decoded;
        for (int k = 0; k < 3; ++k) {
          int const q = quantizeChannel(encodeChannel(stored[k], enc, k), bits);
          decoded[k] = decodeChannel(double(q) / ((1 << bits) - 1), enc, k);
          EXPECT_LE(std::abs(decoded[k] - stored[k]), half_step + 1e-6);
        }
        // The object-space normal the stored channels encode: the frame applied to them (the frame
        // is orthonormal on a plane, so no renormalization enters).
        Eigen::Vector3d const back = renderedFrame(*framed, p.face, p.bary) * decoded;
        for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(back[k] - truth[k]));
        // What a renderer shades with (renormalized) stays within the quantization's reach.
        Eigen::Vector3d const shaded = tangentToObject(renderedFrame(*framed, p.face, p.bary), decoded);
        EXPECT_LE((shaded - Eigen::Vector3d(truth[0], truth[1], truth[2])).norm(), 2 * std::sqrt(3.0) * half_step);
      }
      EXPECT_LE(worst, half_step + 1e-6) << "layout " << layout << ", " << bits << " bits";
      EXPECT_GT(worst, 0.25 * half_step) << "the quantization must show: layout " << layout;
    }
  }
}

// The MikkTSpace reference's per-pixel frame (docs/FORMAT.md §4): on a plane, where the vertex
// frames agree, it decodes as three.js's does; on a curved surface its columns are the
// interpolated, unnormalized N and T and B = w·cross(N, T), and the decoded normals differ a little.
TEST(Tangents, MikkTSpaceFrameRule) {
  Mesh const flat = *withTangentFrames(heightField(4, 4, 0.0));
  Eigen::Vector3d const bary(0.2, 0.3, 0.5);
  Eigen::Vector3d const m = Eigen::Vector3d(0.3, -0.2, 0.9).normalized();
  EXPECT_NEAR((tangentToObject(renderedFrame(flat, 5, bary, FrameRule::kMikkTSpace), m) -
               tangentToObject(renderedFrame(flat, 5, bary), m)).norm(), 0, 1e-12);
  Mesh const curved = *withTangentFrames(heightField(4, 4, 0.4));
  Eigen::Matrix3d const mikk = renderedFrame(curved, 5, bary, FrameRule::kMikkTSpace);
  Eigen::Vector3d n = Eigen::Vector3d::Zero(), t = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    n += bary[k] * curved.attributes.at("NORMAL").row(curved.F(5, k)).transpose();
    t += bary[k] * curved.attributes.at("TANGENT").row(curved.F(5, k)).head<3>().transpose();
  }
  EXPECT_NEAR((mikk.col(0) - t).norm(), 0, 1e-15);
  EXPECT_NEAR((mikk.col(2) - n).norm(), 0, 1e-15);
  EXPECT_NEAR((mikk.col(1) - curved.attributes.at("TANGENT")(curved.F(5, 0), 3) * n.cross(t)).norm(), 0, 1e-15);
  double const d = (tangentToObject(mikk, m) - tangentToObject(renderedFrame(curved, 5, bary), m)).norm();
  EXPECT_GT(d, 0);
  EXPECT_LT(d, 0.05);
}

TEST(Tangents, AMeshWithoutUvsIsRefused) {
  Mesh m = heightField(2, 2, 0.0);
  m.UV.resize(0, 2);
  Result<Mesh> framed = withTangentFrames(m);
  ASSERT_FALSE(framed);
  EXPECT_EQ(framed.status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace sigparam
