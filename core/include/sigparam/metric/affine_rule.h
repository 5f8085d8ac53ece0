// Affine transformation rule for the integrated Hessian outer product H~ and for the integrated
// metric tensor. Paper: Tewari, Snyder, Sander, Gortler, Hoppe, "Signal-Specialized
// Parameterization for Piecewise Linear Reconstruction" (SGP 2004), §4.1 (welsum) and §4.3 (rule);
// IMT: Sander, Gortler, Snyder, Hoppe, "Signal-Specialized Parametrization" (EGWR 2002).
//
// Conventions: the vector of second derivatives of a scalar function is h = [h_ss, h_st, h_tt];
// H~ (3x3, symmetric PSD) is the area integral of sum_k h_k h_k^T. J (2x2) maps texture coordinates
// to canonical coordinates (x = J u + const), so the texture-space Hessian is J^T H J.
#pragma once

#include <Eigen/Core>

namespace sigparam {

// J = X U^-1 with X = [x1-x0 | x2-x0] the face's canonical edge matrix and U = [u1-u0 | u2-u0] its
// texture edge matrix (columns). U must be invertible (non-degenerate texture triangle).
Eigen::Matrix2d textureToCanonical(Eigen::Matrix2d const& X, Eigen::Matrix2d const& U);

// Texture edge matrix U = [u1-u0 | u2-u0] from the three texture coordinates.
Eigen::Matrix2d textureEdgeMatrix(Eigen::Vector2d const& u0, Eigen::Vector2d const& u1,
                                  Eigen::Vector2d const& u2);

// Q(J) of paper §4.3: with J = [[p, q], [r, s]],
// Q = [[p^2, 2pr, r^2], [pq, ps+qr, rs], [q^2, 2qs, s^2]], so that h' = Q h is the vector of second
// derivatives of h∘e where e has Jacobian J.
Eigen::Matrix3d hessianTransform(Eigen::Matrix2d const& J);

// H~' = Q(J) H~ Q(J)^T: H~ (3x3) of a face expressed in the coordinates J maps from.
Eigen::Matrix3d transformHtilde(Eigen::Matrix3d const& htilde, Eigen::Matrix2d const& J);

// IMT' = J^T IMT J (2x2 integrated metric tensor, or the geometric tensor area * I).
Eigen::Matrix2d transformImt(Eigen::Matrix2d const& imt, Eigen::Matrix2d const& J);

// Weighted element sum of paper §4.1: welsum(M) = M00/5 + 2 M02/9 + 4 M11/9 + M22/5.
double welsum(Eigen::Matrix3d const& M);

// The same sum as a linear form: welsum(M) = tr(W·M) for symmetric M, with the symmetric
// W = [[1/5, 0, 1/9], [0, 4/9, 0], [1/9, 0, 1/5]] (what the optimizer differentiates).
Eigen::Matrix3d const& welsumWeights();

// R_f = welsum(H~')/4: the face's piecewise-linear reconstruction error rate (paper §4.1): the
// squared error integrated over the face is about delta^4 R_f for a sample spacing 2*delta in the
// coordinates H~' is expressed in.
double faceLinearError(Eigen::Matrix3d const& htilde_transformed);

// R_f directly from the canonical H~ and J: welsum(Q H~ Q^T)/4.
double faceLinearError(Eigen::Matrix3d const& htilde, Eigen::Matrix2d const& J);

}  // namespace sigparam
