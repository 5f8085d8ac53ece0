#include "sigparam/metric/affine_rule.h"

#include <Eigen/LU>

namespace sigparam {

Eigen::Matrix2d textureToCanonical(Eigen::Matrix2d const& X, Eigen::Matrix2d const& U) {
  return X * U.inverse();
}

Eigen::Matrix2d textureEdgeMatrix(Eigen::Vector2d const& u0, Eigen::Vector2d const& u1,
                                  Eigen::Vector2d const& u2) {
  Eigen::Matrix2d U;
  U.col(0) = u1 - u0;
  U.col(1) = u2 - u0;
  return U;
}

Eigen::Matrix3d hessianTransform(Eigen::Matrix2d const& J) {
  double const p = J(0, 0), q = J(0, 1), r = J(1, 0), s = J(1, 1);
  Eigen::Matrix3d Q;
  Q << p * p, 2 * p * r, r * r,  //
      p * q, p * s + q * r, r * s,  //
      q * q, 2 * q * s, s * s;
  return Q;
}

Eigen::Matrix3d transformHtilde(Eigen::Matrix3d const& htilde, Eigen::Matrix2d const& J) {
  Eigen::Matrix3d const Q = hessianTransform(J);
  return Q * htilde * Q.transpose();
}

Eigen::Matrix2d transformImt(Eigen::Matrix2d const& imt, Eigen::Matrix2d const& J) {
  return J.transpose() * imt * J;
}

double welsum(Eigen::Matrix3d const& M) {
  return M(0, 0) / 5.0 + 2.0 * M(0, 2) / 9.0 + 4.0 * M(1, 1) / 9.0 + M(2, 2) / 5.0;
}

Eigen::Matrix3d const& welsumWeights() {
  static Eigen::Matrix3d const W = [] {
    Eigen::Matrix3d w;
    w << 1.0 / 5, 0, 1.0 / 9,  //
        0, 4.0 / 9, 0,         //
        1.0 / 9, 0, 1.0 / 5;
    return w;
  }();
  return W;
}

double faceLinearError(Eigen::Matrix3d const& htilde_transformed) {
  return welsum(htilde_transformed) / 4.0;
}

double faceLinearError(Eigen::Matrix3d const& htilde, Eigen::Matrix2d const& J) {
  return welsum(transformHtilde(htilde, J)) / 4.0;
}

}  // namespace sigparam
