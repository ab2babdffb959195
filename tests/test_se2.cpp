// SE(2) (core/include/ppcm/core/se2.hpp): every analytic Jacobian against
// central differences on the manifold, with the header's right-perturbation
// convention g (+) tau = g * exp(tau), formed with se2::plus / se2::minus:
//   column k of J_f_g = ( f(g (+) h e_k) (-) f(g) - f(g (+) -h e_k) (-) f(g) ) / 2h.
// Values are checked against homogeneous matrices (products, inverses, the
// exponential series), and the Lie identities against each other.
//
// Tolerances. A central difference with step h has truncation error
// h^2/6 |f'''| and round-off ~ eps |f| / h. With h = 1e-6 and test points of
// magnitude O(1) (translations in [-1, 1], angles in [-3, 3]), truncation is
// ~1e-13 and round-off ~2e-10, so 1e-7 (absolute, plus 1e-7 relative) leaves
// a margin of ~100 without hiding an error in any entry of size >= 1e-6.
// Identities that hold exactly in exact arithmetic are checked to 1e-12.
#include <cmath>
#include <functional>
#include <random>
#include <sstream>
#include <string>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "matrices_near.hpp"

#include "ppcm/core/se2.hpp"

namespace {

namespace se2 = ppcm::se2;
using se2::Jac;
using se2::SE2;
using se2::Tangent;
using se2::Vec2;

constexpr double kStep = 1e-6;
constexpr double kFdTol = 1e-7;     // see the header comment
constexpr double kExactTol = 1e-12;  // identities: only round-off of O(1) values
// Identities through the closed-form Jacobians: their translation column
// divides a cancelling difference by theta^2, which at a random |theta| of
// ~5e-3 already costs eps / theta^2 ~ 1e-11. This bound tests the identities,
// not that accuracy (Se2SmallAngles.ClosedFormsAreAccurate... does).
constexpr double kClosedFormTol = 1e-10;
constexpr int kRandomPoints = 20;

using ppcm::testing_support::matrices_near;

::testing::AssertionResult same_element(const SE2& a, const SE2& b, double tol) {
  return matrices_near(a.matrix(), b.matrix(), tol);
}

Tangent basis(int k, double h) {
  Tangent e = Tangent::Zero();
  e(k) = h;
  return e;
}

// Central differences on the manifold, one per kind of map.
Jac fd_group_to_group(const std::function<SE2(const SE2&)>& f, const SE2& g, double h = kStep) {
  const SE2 y = f(g);
  Jac J;
  for (int k = 0; k < 3; ++k)
    J.col(k) = (se2::minus(f(se2::plus(g, basis(k, h))), y) - se2::minus(f(se2::plus(g, basis(k, -h))), y)) /
               (2 * h);
  return J;
}

Jac fd_tangent_to_group(const std::function<SE2(const Tangent&)>& f, const Tangent& tau, double h = kStep) {
  const SE2 y = f(tau);
  Jac J;
  for (int k = 0; k < 3; ++k)
    J.col(k) = (se2::minus(f(tau + basis(k, h)), y) - se2::minus(f(tau - basis(k, h)), y)) / (2 * h);
  return J;
}

Jac fd_group_to_tangent(const std::function<Tangent(const SE2&)>& f, const SE2& g, double h = kStep) {
  Jac J;
  for (int k = 0; k < 3; ++k) J.col(k) = (f(se2::plus(g, basis(k, h))) - f(se2::plus(g, basis(k, -h)))) / (2 * h);
  return J;
}

// The left Jacobian maps d tau to a left perturbation: exp(tau + d) = exp(Jl d) exp(tau).
Jac fd_left_jacobian_of_exp(const Tangent& tau, double h = kStep) {
  const SE2 y_inv = se2::inverse(se2::exp(tau));
  Jac J;
  for (int k = 0; k < 3; ++k)
    J.col(k) = (se2::log(se2::compose(se2::exp(tau + basis(k, h)), y_inv)) -
                se2::log(se2::compose(se2::exp(tau - basis(k, h)), y_inv))) /
               (2 * h);
  return J;
}

class Sampler {
 public:
  explicit Sampler(unsigned seed) : rng_(seed) {}
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  Vec2 point() { return {uniform(-1, 1), uniform(-1, 1)}; }
  SE2 element() { return {point(), uniform(-3, 3)}; }
  // |theta| < 3 < pi: inside the domain where log inverts exp.
  Tangent tangent() { return {uniform(-1, 1), uniform(-1, 1), uniform(-3, 3)}; }

 private:
  std::mt19937 rng_;
};

// exp of a 3x3 matrix by its power series; for |theta| <= pi and |rho| <= 2,
// 40 terms leave a remainder far below 1e-15.
Eigen::Matrix3d series_exp(const Eigen::Matrix3d& X) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Identity(), term = Eigen::Matrix3d::Identity();
  for (int k = 1; k < 40; ++k) {
    term = term * X / k;
    sum += term;
  }
  return sum;
}

// --- values --------------------------------------------------------------

TEST(Se2Values, MatchHomogeneousMatrices) {
  Sampler s(11);
  for (int n = 0; n < kRandomPoints; ++n) {
    const SE2 a = s.element(), b = s.element();
    const Vec2 p = s.point();
    const Tangent tau = s.tangent();
    EXPECT_TRUE(matrices_near(se2::compose(a, b).matrix(), a.matrix() * b.matrix(), kExactTol));
    EXPECT_TRUE(matrices_near(se2::inverse(a).matrix(), a.matrix().inverse(), kExactTol));
    EXPECT_TRUE(matrices_near(se2::exp(tau).matrix(), series_exp(se2::hat(tau)), kExactTol));
    const Eigen::Vector3d ph = a.matrix() * Eigen::Vector3d(p.x(), p.y(), 1.0);
    EXPECT_TRUE(matrices_near(se2::act(a, p), ph.head<2>(), kExactTol));
  }
}

TEST(Se2Values, HatVeeRoundTrip) {
  Sampler s(12);
  for (int n = 0; n < kRandomPoints; ++n) {
    const Tangent tau = s.tangent();
    EXPECT_TRUE(matrices_near(se2::vee(se2::hat(tau)), tau, 0.0));
    // hat is the se(2) matrix [[0, -theta, rho_x], [theta, 0, rho_y], [0, 0, 0]].
    Eigen::Matrix3d m;
    m << 0, -tau(2), tau(0), tau(2), 0, tau(1), 0, 0, 0;
    EXPECT_TRUE(matrices_near(se2::hat(tau), m, 0.0));
    EXPECT_TRUE(matrices_near(se2::hat(se2::vee(m)), m, 0.0));
  }
}

TEST(Se2Values, ExpLogRoundTrip) {
  Sampler s(13);
  for (int n = 0; n < kRandomPoints; ++n) {
    const Tangent tau = s.tangent();
    EXPECT_TRUE(matrices_near(se2::log(se2::exp(tau)), tau, kExactTol));
    const SE2 g = s.element();
    EXPECT_TRUE(same_element(se2::exp(se2::log(g)), g, kExactTol));
    const Tangent d = s.tangent();
    EXPECT_TRUE(matrices_near(se2::minus(se2::plus(g, d), g), d, kExactTol));
  }
}

TEST(Se2Values, LogWrapsTheAngleIntoMinusPiPi) {
  // An element stored with angle beyond pi is the same rotation; log returns
  // the representative in (-pi, pi] and exp(log g) is g.
  const SE2 g{Vec2(0.3, -0.2), M_PI + 0.1};
  const Tangent tau = se2::log(g);
  EXPECT_NEAR(tau(2), -M_PI + 0.1, kExactTol);
  EXPECT_TRUE(same_element(se2::exp(tau), g, kExactTol));
}

// --- Jacobians against central differences ----------------------------------

TEST(Se2Jacobians, Compose) {
  Sampler s(21);
  for (int n = 0; n < kRandomPoints; ++n) {
    const SE2 a = s.element(), b = s.element();
    Jac J_a, J_b;
    se2::compose(a, b, &J_a, &J_b);
    EXPECT_TRUE(matrices_near(J_a, fd_group_to_group([&](const SE2& x) { return se2::compose(x, b); }, a), kFdTol,
                              kFdTol));
    EXPECT_TRUE(matrices_near(J_b, fd_group_to_group([&](const SE2& x) { return se2::compose(a, x); }, b), kFdTol,
                              kFdTol));
  }
}

TEST(Se2Jacobians, Inverse) {
  Sampler s(22);
  for (int n = 0; n < kRandomPoints; ++n) {
    const SE2 g = s.element();
    Jac J;
    se2::inverse(g, &J);
    EXPECT_TRUE(matrices_near(J, fd_group_to_group([](const SE2& x) { return se2::inverse(x); }, g), kFdTol, kFdTol));
  }
}

TEST(Se2Jacobians, Exp) {
  Sampler s(23);
  for (int n = 0; n < kRandomPoints; ++n) {
    const Tangent tau = s.tangent();
    Jac J;
    se2::exp(tau, &J);
    EXPECT_TRUE(matrices_near(J, fd_tangent_to_group([](const Tangent& t) { return se2::exp(t); }, tau), kFdTol,
                              kFdTol));
  }
}

TEST(Se2Jacobians, Log) {
  Sampler s(24);
  for (int n = 0; n < kRandomPoints; ++n) {
    const SE2 g = s.element();  // |angle| <= 3: the log stays on one branch within h
    Jac J;
    se2::log(g, &J);
    EXPECT_TRUE(matrices_near(J, fd_group_to_tangent([](const SE2& x) { return se2::log(x); }, g), kFdTol, kFdTol));
  }
}

TEST(Se2Jacobians, Act) {
  Sampler s(25);
  for (int n = 0; n < kRandomPoints; ++n) {
    const SE2 g = s.element();
    const Vec2 p = s.point();
    Eigen::Matrix<double, 2, 3> J_g;
    Eigen::Matrix2d J_p;
    se2::act(g, p, &J_g, &J_p);
    Eigen::Matrix<double, 2, 3> fd_g;
    for (int k = 0; k < 3; ++k)
      fd_g.col(k) =
          (se2::act(se2::plus(g, basis(k, kStep)), p) - se2::act(se2::plus(g, basis(k, -kStep)), p)) / (2 * kStep);
    Eigen::Matrix2d fd_p;
    for (int k = 0; k < 2; ++k) {
      const Vec2 e = Vec2::Unit(k) * kStep;
      fd_p.col(k) = (se2::act(g, p + e) - se2::act(g, p - e)) / (2 * kStep);
    }
    EXPECT_TRUE(matrices_near(J_g, fd_g, kFdTol, kFdTol));
    EXPECT_TRUE(matrices_near(J_p, fd_p, kFdTol, kFdTol));
  }
}

TEST(Se2Jacobians, LeftJacobianOfExp) {
  Sampler s(26);
  for (int n = 0; n < kRandomPoints; ++n) {
    const Tangent tau = s.tangent();
    EXPECT_TRUE(matrices_near(se2::left_jacobian(tau), fd_left_jacobian_of_exp(tau), kFdTol, kFdTol));
  }
}

// --- Lie identities --------------------------------------------------------

TEST(Se2Identities, JacobiansAndInverses) {
  Sampler s(31);
  for (int n = 0; n < kRandomPoints; ++n) {
    const Tangent tau = s.tangent();
    const Jac Jr = se2::right_jacobian(tau), Jl = se2::left_jacobian(tau);
    EXPECT_TRUE(matrices_near(Jr * se2::right_jacobian_inverse(tau), Jac::Identity(), kClosedFormTol));
    EXPECT_TRUE(matrices_near(Jl * se2::left_jacobian_inverse(tau), Jac::Identity(), kClosedFormTol));
    EXPECT_TRUE(matrices_near(Jl, se2::right_jacobian(-tau), kClosedFormTol));
    EXPECT_TRUE(matrices_near(se2::adjoint(se2::exp(tau)), Jl * se2::right_jacobian_inverse(tau), kClosedFormTol));
    Jac J_exp, J_log;
    se2::exp(tau, &J_exp);
    se2::log(se2::exp(tau), &J_log);
    EXPECT_TRUE(matrices_near(J_exp, Jr, 0.0));
    EXPECT_TRUE(matrices_near(J_log, se2::right_jacobian_inverse(tau), kClosedFormTol));
  }
}

TEST(Se2Identities, Adjoint) {
  Sampler s(32);
  for (int n = 0; n < kRandomPoints; ++n) {
    const SE2 g = s.element(), b = s.element();
    const Tangent tau = s.tangent();
    const Jac Ad = se2::adjoint(g);
    // g exp(tau) = exp(Ad(g) tau) g
    EXPECT_TRUE(same_element(se2::compose(g, se2::exp(tau)), se2::compose(se2::exp(Ad * tau), g), kExactTol));
    // Ad is the matrix of tau -> vee(g hat(tau) g^-1), a homomorphism.
    EXPECT_TRUE(matrices_near(Ad * tau, se2::vee(g.matrix() * se2::hat(tau) * g.matrix().inverse()), kExactTol));
    EXPECT_TRUE(matrices_near(se2::adjoint(se2::compose(g, b)), Ad * se2::adjoint(b), kExactTol));
    EXPECT_TRUE(matrices_near(se2::adjoint(se2::inverse(g)), Ad.inverse(), kExactTol));
  }
}

TEST(Se2Identities, SmallAdjointIsTheLieBracket) {
  Sampler s(33);
  for (int n = 0; n < kRandomPoints; ++n) {
    const Tangent xi = s.tangent(), eta = s.tangent();
    const Eigen::Matrix3d X = se2::hat(xi), Y = se2::hat(eta);
    EXPECT_TRUE(matrices_near(se2::small_adjoint(xi) * eta, se2::vee(X * Y - Y * X), kExactTol));
    // ad(xi) = d/dt Ad(exp(t xi)) at t = 0 (central difference, as above).
    const Jac fd = (se2::adjoint(se2::exp(kStep * xi)) - se2::adjoint(se2::exp(-kStep * xi))) / (2 * kStep);
    EXPECT_TRUE(matrices_near(se2::small_adjoint(xi), fd, kFdTol, kFdTol));
  }
}

// --- the Taylor branch and angles near pi -----------------------------------

// |theta| = 1e-8 and 0 are on the Taylor branch (|theta| < 1e-6 in se2.cpp).
// The step is 1e-7 there so that both samples stay on that branch; round-off
// is then ~eps/h = 2e-9, still well below kFdTol.
TEST(Se2SmallAngles, JacobiansOnTheTaylorBranch) {
  constexpr double kSmallStep = 1e-7;
  Sampler s(41);
  for (double th : {1e-8, -1e-8, 0.0}) {
    for (int n = 0; n < 5; ++n) {
      SCOPED_TRACE("theta = " + std::to_string(th));
      const Tangent tau(s.uniform(-1, 1), s.uniform(-1, 1), th);
      Jac J_exp;
      const SE2 g = se2::exp(tau, &J_exp);
      EXPECT_TRUE(matrices_near(
          J_exp, fd_tangent_to_group([](const Tangent& t) { return se2::exp(t); }, tau, kSmallStep), kFdTol, kFdTol));
      EXPECT_TRUE(matrices_near(se2::left_jacobian(tau), fd_left_jacobian_of_exp(tau, kSmallStep), kFdTol, kFdTol));
      Jac J_log;
      se2::log(g, &J_log);
      EXPECT_TRUE(matrices_near(
          J_log, fd_group_to_tangent([](const SE2& x) { return se2::log(x); }, g, kSmallStep), kFdTol, kFdTol));
      EXPECT_TRUE(matrices_near(se2::log(g), tau, kExactTol));
      EXPECT_TRUE(matrices_near(g.matrix(), series_exp(se2::hat(tau)), kExactTol));
      EXPECT_TRUE(matrices_near(se2::right_jacobian(tau) * se2::right_jacobian_inverse(tau), Jac::Identity(),
                                kClosedFormTol));
      EXPECT_TRUE(matrices_near(se2::left_jacobian(tau), se2::right_jacobian(-tau), kClosedFormTol));
      EXPECT_TRUE(matrices_near(se2::adjoint(g), se2::left_jacobian(tau) * se2::right_jacobian_inverse(tau),
                                kClosedFormTol));
    }
  }
}

// The right Jacobian of exp as a series in theta, to O(theta^4): a reference
// for small angles that has no cancellation.
Jac series_right_jacobian(const Tangent& tau) {
  const double x = tau(0), y = tau(1), t = tau(2), t2 = t * t;
  const double a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0;  // sin(t)/t
  const double b = t / 2.0 - t * t2 / 24.0;           // (1 - cos t)/t
  const double p = t / 6.0 - t * t2 / 120.0;          // (t - sin t)/t^2
  const double q = -0.5 + t2 / 24.0;                  // (cos t - 1)/t^2
  Jac J = Jac::Identity();
  J(0, 0) = a;
  J(0, 1) = b;
  J(1, 0) = -b;
  J(1, 1) = a;
  J(0, 2) = p * x + q * y;
  J(1, 2) = -q * x + p * y;
  return J;
}

// Just above the Taylor threshold the closed forms are still used; they must
// remain as accurate as the series there (the series' own truncation is
// below 1e-20 for theta <= 1e-4). Evaluated naively, (cos t - 1)/t^2 and
// (t - sin t)/t^2 lose eps/t^2 (1e-4 at t = 1e-6); written without the
// cancellation (1 - cos t = 2 sin^2(t/2), a series for t - sin t at small t)
// they are exact to ~1e-16, so 1e-9 (and 1e-12 for exp's translation, which
// loses eps/t) is loose for any correct implementation.
TEST(Se2SmallAngles, ClosedFormsAreAccurateJustAboveTheTaylorBranch) {
  Sampler s(42);
  for (double th : {1.0001e-6, 3e-6, 1e-5, 1e-4, -2e-6}) {
    SCOPED_TRACE("theta = " + std::to_string(th));
    const Tangent tau(s.uniform(-1, 1), s.uniform(-1, 1), th);
    const Jac ref = series_right_jacobian(tau);
    EXPECT_TRUE(matrices_near(se2::right_jacobian(tau), ref, 1e-9));
    EXPECT_TRUE(matrices_near(se2::left_jacobian(tau), series_right_jacobian(-tau), 1e-9));
    EXPECT_TRUE(matrices_near(se2::exp(tau).matrix(), series_exp(se2::hat(tau)), 1e-12));
  }
}

// Near pi: the closed forms have no singularity there (only at 2 pi for the
// inverse Jacobians), and the samples at pi - 1e-3 +- h stay on one side of
// the log's branch cut.
TEST(Se2NearPi, JacobiansAndRoundTrip) {
  Sampler s(43);
  for (double th : {M_PI - 1e-3, -(M_PI - 1e-3), M_PI - 1e-5}) {
    for (int n = 0; n < 5; ++n) {
      SCOPED_TRACE("theta = " + std::to_string(th));
      const Tangent tau(s.uniform(-1, 1), s.uniform(-1, 1), th);
      Jac J_exp;
      const SE2 g = se2::exp(tau, &J_exp);
      EXPECT_TRUE(matrices_near(J_exp, fd_tangent_to_group([](const Tangent& t) { return se2::exp(t); }, tau),
                                kFdTol, kFdTol));
      Jac J_log;
      se2::log(g, &J_log);
      EXPECT_TRUE(matrices_near(J_log, fd_group_to_tangent([](const SE2& x) { return se2::log(x); }, g), kFdTol,
                                kFdTol));
      EXPECT_TRUE(matrices_near(se2::log(g), tau, kExactTol));
      EXPECT_TRUE(matrices_near(g.matrix(), series_exp(se2::hat(tau)), kExactTol));
      EXPECT_TRUE(matrices_near(se2::adjoint(g), se2::left_jacobian(tau) * se2::right_jacobian_inverse(tau),
                                kClosedFormTol));
      Jac J_inv;
      se2::inverse(g, &J_inv);
      EXPECT_TRUE(
          matrices_near(J_inv, fd_group_to_group([](const SE2& x) { return se2::inverse(x); }, g), kFdTol, kFdTol));
    }
  }
}

}  // namespace
