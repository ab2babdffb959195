#include "ppcm/core/se2.hpp"

#include <cmath>

#include <Eigen/LU>

namespace ppcm::se2 {
namespace {

// The coefficients of exp and its Jacobians, written so that none cancels:
//   A = sin(t)/t,  c1 = (1 - cos t)/t^2 = 2 sin^2(t/2)/t^2,  c2 = (t - sin t)/t^2,
// with series where the closed forms divide by a vanishing t.
struct Coefficients {
  double A, c1, c2;
};
Coefficients coefficients(double t) {
  const double t2 = t * t;
  Coefficients c;
  if (std::abs(t) < 1e-4) {
    c.A = 1.0 - t2 / 6.0;
    c.c1 = 0.5 - t2 / 24.0;
  } else {
    const double h = std::sin(0.5 * t) / t;
    c.A = std::sin(t) / t;
    c.c1 = 2.0 * h * h;
  }
  c.c2 = std::abs(t) < 1e-2 ? t / 6.0 - t * t2 / 120.0 + t * t2 * t2 / 5040.0 : (t - std::sin(t)) / t2;
  return c;
}

double wrap_angle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

}  // namespace

Eigen::Matrix2d SE2::rotation() const {
  const double c = std::cos(angle), s = std::sin(angle);
  Eigen::Matrix2d R;
  R << c, -s, s, c;
  return R;
}

Eigen::Matrix3d SE2::matrix() const {
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  M.topLeftCorner<2, 2>() = rotation();
  M.topRightCorner<2, 1>() = t;
  return M;
}

SE2 compose(const SE2& a, const SE2& b, Jac* J_ab_a, Jac* J_ab_b) {
  if (J_ab_a) *J_ab_a = adjoint(inverse(b));
  if (J_ab_b) J_ab_b->setIdentity();
  return {a.t + a.rotation() * b.t, a.angle + b.angle};
}

SE2 inverse(const SE2& g, Jac* J_ginv_g) {
  if (J_ginv_g) *J_ginv_g = -adjoint(g);
  return {-(g.rotation().transpose() * g.t), -g.angle};
}

SE2 exp(const Tangent& tau, Jac* J_g_tau) {
  const Coefficients k = coefficients(tau(2));
  const double A = k.A, B = k.c1 * tau(2);  // V = [[A, -B], [B, A]]
  if (J_g_tau) *J_g_tau = right_jacobian(tau);
  return {Vec2(A * tau(0) - B * tau(1), B * tau(0) + A * tau(1)), tau(2)};
}

Tangent log(const SE2& g, Jac* J_tau_g) {
  // Within (-pi, pi] already (the usual case): no sin, cos and atan2.
  const double th = g.angle > -M_PI && g.angle <= M_PI ? g.angle : wrap_angle(g.angle);
  const Coefficients k = coefficients(th);
  const double A = k.A, B = k.c1 * th;
  const double d = A * A + B * B;  // det V > 0 for |theta| <= pi
  Tangent tau((A * g.t.x() + B * g.t.y()) / d, (-B * g.t.x() + A * g.t.y()) / d, th);
  if (J_tau_g) *J_tau_g = right_jacobian_inverse(tau);
  return tau;
}

Vec2 act(const SE2& g, const Vec2& p, Eigen::Matrix<double, 2, 3>* J_gp_g,
         Eigen::Matrix2d* J_gp_p) {
  const Eigen::Matrix2d R = g.rotation();
  if (J_gp_g) {
    J_gp_g->leftCols<2>() = R;
    J_gp_g->col(2) = R * perp(p);
  }
  if (J_gp_p) *J_gp_p = R;
  return g.t + R * p;
}

Jac adjoint(const SE2& g) {
  Jac Ad = Jac::Identity();
  Ad.topLeftCorner<2, 2>() = g.rotation();
  Ad(0, 2) = g.t.y();
  Ad(1, 2) = -g.t.x();
  return Ad;
}

Jac small_adjoint(const Tangent& xi) {
  Jac ad = Jac::Zero();
  ad(0, 1) = -xi(2);
  ad(1, 0) = xi(2);
  ad(0, 2) = xi(1);
  ad(1, 2) = -xi(0);
  return ad;
}

Jac right_jacobian(const Tangent& tau) {
  const double x = tau(0), y = tau(1), th = tau(2);
  const Coefficients k = coefficients(th);
  Jac J = Jac::Identity();
  J(0, 0) = k.A;
  J(0, 1) = k.c1 * th;
  J(1, 0) = -k.c1 * th;
  J(1, 1) = k.A;
  J(0, 2) = x * k.c2 - y * k.c1;  // (th x - y + y cos - x sin) / th^2
  J(1, 2) = x * k.c1 + y * k.c2;  // (x + th y - x cos - y sin) / th^2
  return J;
}

Jac left_jacobian(const Tangent& tau) {
  const double x = tau(0), y = tau(1), th = tau(2);
  const Coefficients k = coefficients(th);
  Jac J = Jac::Identity();
  J(0, 0) = k.A;
  J(0, 1) = -k.c1 * th;
  J(1, 0) = k.c1 * th;
  J(1, 1) = k.A;
  J(0, 2) = x * k.c2 + y * k.c1;   // (th x + y - y cos - x sin) / th^2
  J(1, 2) = -x * k.c1 + y * k.c2;  // (-x + th y + x cos - y sin) / th^2
  return J;
}

// Both Jacobians are [[M, m], [0, 1]]; the inverse is [[M^-1, -M^-1 m], [0, 1]].
static Jac invert_block_jacobian(const Jac& J) {
  Jac Ji = Jac::Identity();
  const Eigen::Matrix2d Mi = J.topLeftCorner<2, 2>().inverse();
  Ji.topLeftCorner<2, 2>() = Mi;
  Ji.topRightCorner<2, 1>() = -Mi * J.topRightCorner<2, 1>();
  return Ji;
}

Jac right_jacobian_inverse(const Tangent& tau) { return invert_block_jacobian(right_jacobian(tau)); }
Jac left_jacobian_inverse(const Tangent& tau) { return invert_block_jacobian(left_jacobian(tau)); }

Eigen::Matrix3d hat(const Tangent& tau) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  m(0, 1) = -tau(2);
  m(1, 0) = tau(2);
  m(0, 2) = tau(0);
  m(1, 2) = tau(1);
  return m;
}

Tangent vee(const Eigen::Matrix3d& m) { return {m(0, 2), m(1, 2), m(1, 0)}; }

SE2 plus(const SE2& g, const Tangent& tau) { return compose(g, exp(tau)); }
Tangent minus(const SE2& b, const SE2& a) { return log(compose(inverse(a), b)); }

}  // namespace ppcm::se2
