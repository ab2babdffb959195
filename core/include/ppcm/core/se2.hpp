// Planar rigid-body motions SE(2) with optional Jacobian outputs.
//
// Conventions (as in manif): an element g = (t, angle); the tangent vector is
// tau = (rho_x, rho_y, theta); perturbations are on the right, g (+) tau =
// g * exp(tau), and a Jacobian J_out_in maps a right perturbation of `in` to
// one of `out`. A null Jacobian pointer means "not needed".
#pragma once

#include <cmath>

#include <Eigen/Core>

namespace ppcm::se2 {

using Vec2 = Eigen::Vector2d;
using Tangent = Eigen::Vector3d;   // (rho_x, rho_y, theta)
using Jac = Eigen::Matrix3d;

struct SE2 {
  Vec2 t = Vec2::Zero();
  double angle = 0.0;

  static SE2 identity() { return {}; }
  Eigen::Matrix2d rotation() const;
  Eigen::Matrix3d matrix() const;  // homogeneous 3x3
};

// The planar cross product and the 90-degree rotation perp(v) = (-v_y, v_x).
inline double cross(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }
inline Vec2 perp(const Vec2& v) { return {-v.y(), v.x()}; }
inline Vec2 unit(double angle) { return {std::cos(angle), std::sin(angle)}; }

SE2 compose(const SE2& a, const SE2& b, Jac* J_ab_a = nullptr, Jac* J_ab_b = nullptr);
SE2 inverse(const SE2& g, Jac* J_ginv_g = nullptr);
SE2 exp(const Tangent& tau, Jac* J_g_tau = nullptr);
Tangent log(const SE2& g, Jac* J_tau_g = nullptr);
// Transforms a point: g * p. J_gp_g is 2x3, J_gp_p is 2x2.
Vec2 act(const SE2& g, const Vec2& p, Eigen::Matrix<double, 2, 3>* J_gp_g = nullptr,
         Eigen::Matrix2d* J_gp_p = nullptr);

// Adjoint Ad(g): maps a tangent at g (right) to the identity (left):
// g * exp(tau) = exp(Ad(g) tau) * g.
Jac adjoint(const SE2& g);
// Small adjoint ad(xi): ad(xi) eta = [xi, eta] (Lie bracket).
Jac small_adjoint(const Tangent& xi);

// Right and left Jacobians of exp and their inverses.
Jac right_jacobian(const Tangent& tau);
Jac left_jacobian(const Tangent& tau);
Jac right_jacobian_inverse(const Tangent& tau);
Jac left_jacobian_inverse(const Tangent& tau);

// hat: R^3 -> se(2) (3x3 matrix), vee its inverse. Both linear; their
// Jacobians are constant selections, so they take none.
Eigen::Matrix3d hat(const Tangent& tau);
Tangent vee(const Eigen::Matrix3d& m);

// g (+) tau and b (-) a, the right plus/minus used by the tests.
SE2 plus(const SE2& g, const Tangent& tau);
Tangent minus(const SE2& b, const SE2& a);

}  // namespace ppcm::se2
