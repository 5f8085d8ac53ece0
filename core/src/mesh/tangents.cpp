// Tangent frames (mesh/tangents.h, docs/FORMAT.md §7.1).
#include "sigparam/mesh/tangents.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <vector>

#include "sigparam/mesh/normals.h"

namespace sigparam {
namespace {

using Eigen::Vector3d;

// A unit vector orthogonal to the unit vector n (deterministic): the coordinate axis least aligned
// with n, made orthogonal to it.
Vector3d anyOrthogonal(Vector3d const& n) {
  Eigen::Index axis = 0;
  n.cwiseAbs().minCoeff(&axis);
  Vector3d a = Vector3d::Zero();
  a[axis] = 1;
  return (a - n * n.dot(a)).normalized();
}

// The angle at corner k of face f.
double cornerAngle(Mesh const& mesh, int f, int k) {
  Vector3d const p = mesh.V.row(mesh.F(f, k)).transpose();
  Vector3d const a = mesh.V.row(mesh.F(f, (k + 1) % 3)).transpose() - p;
  Vector3d const b = mesh.V.row(mesh.F(f, (k + 2) % 3)).transpose() - p;
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

Result<Mesh> withTangentFrames(Mesh const& in) {
  if (!in.hasUV()) return invalidArgument("tangents: the mesh has no TEXCOORD_0");
  int const nv = in.numVertices();
  int const nf = in.numFaces();
  MatrixX3d normals;
  if (auto it = in.attributes.find("NORMAL"); it != in.attributes.end()) {
    if (it->second.rows() != nv || it->second.cols() != 3)
      return invalidArgument("tangents: NORMAL is not #V by 3");
    normals = it->second;
  } else {
    normals = angleWeightedVertexNormals(in);
  }

  // Per face: geometric normal, tangent ∂p/∂u, bitangent −∂p/∂v, handedness (0: degenerate UVs).
  std::vector<Vector3d> face_n(static_cast<size_t>(nf)), face_t(static_cast<size_t>(nf));
  std::vector<int> hand(static_cast<size_t>(nf), 0);
  for (int f = 0; f < nf; ++f) {
    Vector3d const p0 = in.V.row(in.F(f, 0)).transpose();
    Vector3d const e1 = in.V.row(in.F(f, 1)).transpose() - p0;
    Vector3d const e2 = in.V.row(in.F(f, 2)).transpose() - p0;
    Eigen::Vector2d const u0 = in.UV.row(in.F(f, 0)).transpose();
    Eigen::Vector2d const d1 = in.UV.row(in.F(f, 1)).transpose() - u0;
    Eigen::Vector2d const d2 = in.UV.row(in.F(f, 2)).transpose() - u0;
    face_n[size_t(f)] = e1.cross(e2);
    double const r = d1.x() * d2.y() - d2.x() * d1.y();
    if (r == 0 || !std::isfinite(r)) continue;
    Vector3d const t = (e1 * d2.y() - e2 * d1.y()) / r;
    Vector3d const b = -(e2 * d1.x() - e1 * d2.x()) / r;
    double const s = face_n[size_t(f)].cross(t).dot(b);
    if (!(std::abs(s) > 0) || !t.allFinite()) continue;
    face_t[size_t(f)] = t;
    hand[size_t(f)] = s > 0 ? 1 : -1;
  }

  // Unit normals; a zero one takes its first non-degenerate face's normal.
  for (int v = 0; v < nv; ++v) {
    double const len = normals.row(v).norm();
    if (len > 0 && std::isfinite(len)) normals.row(v) /= len;
    else normals.row(v).setZero();
  }
  for (int f = 0; f < nf; ++f) {
    double const len = face_n[size_t(f)].norm();
    if (!(len > 0)) continue;
    for (int k = 0; k < 3; ++k)
      if (normals.row(in.F(f, k)).squaredNorm() == 0) normals.row(in.F(f, k)) = face_n[size_t(f)].transpose() / len;
  }
  for (int v = 0; v < nv; ++v)
    if (normals.row(v).squaredNorm() == 0) normals.row(v) << 0, 0, 1;

  // The handedness of a vertex is its first non-degenerate corner's; corners of the other sign
  // move to a copy of the vertex.
  std::vector<int> primary(static_cast<size_t>(nv), 0);
  for (int f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      if (int& p = primary[size_t(in.F(f, k))]; p == 0) p = hand[size_t(f)];
  Mesh out = in;
  std::vector<int> copy_of(static_cast<size_t>(nv), -1);
  std::vector<int> source;  // the original of each appended vertex
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      int const v = in.F(f, k);
      if (hand[size_t(f)] == 0 || hand[size_t(f)] == primary[size_t(v)]) continue;
      if (copy_of[size_t(v)] < 0) {
        copy_of[size_t(v)] = nv + static_cast<int>(source.size());
        source.push_back(v);
      }
      out.F(f, k) = copy_of[size_t(v)];
    }
  }
  int const total = nv + static_cast<int>(source.size());
  auto extend = [&](auto& m) {
    auto const old = m;
    m.resize(total, old.cols());
    m.topRows(nv) = old;
    for (size_t i = 0; i < source.size(); ++i) m.row(nv + Eigen::Index(i)) = old.row(source[i]);
  };
  extend(out.V);
  extend(out.UV);
  for (auto& [name, values] : out.attributes) extend(values);
  extend(normals);
  std::vector<int> w(static_cast<size_t>(total));
  for (int v = 0; v < total; ++v) {
    int const p = primary[size_t(v < nv ? v : source[size_t(v - nv)])];
    w[size_t(v)] = v < nv ? (p < 0 ? -1 : 1) : -p;
  }

  // Angle-weighted sums of the corners' tangents projected onto each vertex's tangent plane.
  MatrixX3d sum = MatrixX3d::Zero(total, 3);
  for (int f = 0; f < nf; ++f) {
    if (hand[size_t(f)] == 0) continue;
    for (int k = 0; k < 3; ++k) {
      int const v = out.F(f, k);
      Vector3d const n = normals.row(v).transpose();
      Vector3d t = face_t[size_t(f)] - n * n.dot(face_t[size_t(f)]);
      double const len = t.norm();
      if (!(len > 0) || !std::isfinite(len)) continue;
      sum.row(v) += (cornerAngle(in, f, k) / len) * t.transpose();
    }
  }
  Eigen::MatrixXd tangents(total, 4);
  for (int v = 0; v < total; ++v) {
    Vector3d const n = normals.row(v).transpose();
    Vector3d t = sum.row(v).transpose();
    t -= n * n.dot(t);
    double const len = t.norm();
    t = len > 1e-12 * sum.row(v).norm() && len > 0 && std::isfinite(len) ? Vector3d(t / len) : anyOrthogonal(n);
    tangents.row(v) << t.x(), t.y(), t.z(), double(w[size_t(v)]);
  }
  // The frame as result.glb stores it (float32), so that the bake and a reader of the file decode
  // with the same numbers.
  out.attributes["NORMAL"] = normals.cast<float>().cast<double>();
  out.attributes["TANGENT"] = tangents.cast<float>().cast<double>();
  return out;
}

FrameSource::FrameSource(Mesh const& mesh)
    : F(&mesh.F), normals(&mesh.attributes.at("NORMAL")), tangents(&mesh.attributes.at("TANGENT")) {}

Eigen::Matrix3d renderedFrame(Mesh const& mesh, int face, Eigen::Vector3d const& bary, FrameRule rule) {
  return renderedFrame(FrameSource(mesh), face, bary, rule);
}

Eigen::Matrix3d renderedFrame(FrameSource const& frames, int face, Eigen::Vector3d const& bary, FrameRule rule) {
  Eigen::MatrixXd const& normals = *frames.normals;
  Eigen::MatrixXd const& tangents = *frames.tangents;
  MatrixX3i const& F = *frames.F;
  Vector3d t = Vector3d::Zero(), b = Vector3d::Zero(), n = Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    int const v = F(face, k);
    Vector3d const nv = normals.row(v).transpose();
    Vector3d const tv = tangents.row(v).head<3>().transpose();
    t += bary[k] * tv;
    b += bary[k] * (nv.cross(tv) * tangents(v, 3));
    n += bary[k] * nv;
  }
  Eigen::Matrix3d frame;
  if (rule == FrameRule::kMikkTSpace) {
    frame.col(0) = t;
    frame.col(1) = tangents(F(face, 0), 3) * n.cross(t);
    frame.col(2) = n;
    return frame;
  }
  frame.col(0) = t.normalized();
  frame.col(1) = b.normalized();
  frame.col(2) = n.normalized();
  return frame;
}

Eigen::Vector3d objectToTangent(Eigen::Matrix3d const& frame, Eigen::Vector3d const& n) {
  // Cramer's rule: the frame's columns are unit vectors (three.js's rule) or MikkTSpace's
  // unnormalized ones; a frame whose determinant is a rounding error of its columns' volume is
  // singular.
  double const det = frame.determinant();
  double const volume = frame.col(0).norm() * frame.col(1).norm() * frame.col(2).norm();
  if (!(std::abs(det) > 16 * std::numeric_limits<double>::epsilon() * volume)) return Vector3d(0, 0, 1);
  Vector3d const m = (frame.inverse() * n).eval();
  double const len = m.norm();
  return len > 0 && std::isfinite(len) ? Vector3d(m / len) : Vector3d(0, 0, 1);
}

Eigen::Vector3d tangentToObject(Eigen::Matrix3d const& frame, Eigen::Vector3d const& m) {
  Vector3d const n = frame * m;
  double const len = n.norm();
  return len > 0 && std::isfinite(len) ? Vector3d(n / len) : Vector3d::Zero();
}

}  // namespace sigparam
