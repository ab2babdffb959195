// The Newton iteration itself: quadratic convergence (it needs K_J), the
// structured elimination against the dense reference, the singular straight
// configuration, and option checking.
#include <cmath>

#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "arrowhead_solve.hpp"  // solvers/newton: the structured step's block elimination
#include "ppcm/solvers/equilibrated_solve.hpp"
#include "ppcm/problems/forward_residual.hpp"
#include "ppcm/solvers/dense_newton_system.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm {
namespace {

struct Solved {
  Model model;
  Inputs u;
  Wrench load;
  Eigen::VectorXd x;
};

Solved bent_equilibrium(bool axial = false) {
  Solved s{default_model(), Inputs(), Wrench(1, -2, 0.05), {}};
  s.model.discretization.axial_compliance = axial;
  s.u << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2;
  const ForwardResult r = solve_forward(s.model, s.u, s.load, {});
  EXPECT_TRUE(r.report.converged()) << r.report.message;
  s.x = r.state;
  return s;
}

// A start a few percent away from the equilibrium in every unknown.
Eigen::VectorXd perturbed(const Eigen::VectorXd& x, double amount) {
  Eigen::VectorXd p = x;
  for (int i = 0; i < p.size(); ++i) p(i) += amount * (0.3 + std::abs(x(i))) * std::sin(1.7 * i + 0.4);
  return p;
}

TEST(Newton, ConvergesQuadratically) {
  for (const char* name : {"newton", "newton-dense"}) {
    const Solved s = bent_equilibrium();
    ForwardEquilibrium p(s.model, s.u, s.load);
    Eigen::VectorXd x = perturbed(s.x, 0.02);
    const SolveReport rep = make_forward_backend(name)->solve(p, &x);
    ASSERT_TRUE(rep.converged()) << rep.message;
    // Wherever the residual is still well above round-off (1e-12) and the
    // full step was taken, r_{k+1} <= C r_k^2. C depends on the problem's
    // scaling (~1e2 here); a linearly converging iteration with rate rho has
    // C = rho / r_k, which passes 1e3 once r_k < 1e-3 rho.
    int quadratic_steps = 0;
    for (size_t k = 1; k < rep.history.size(); ++k) {
      const double r0 = rep.history[k - 1].residual_inf, r1 = rep.history[k].residual_inf;
      if (r0 < 1e-2 && r1 > 1e-12 && rep.history[k].step_fraction == 1.0) {
        EXPECT_LT(r1 / (r0 * r0), 1e3) << name << " iteration " << k << ": " << r0 << " -> " << r1;
        ++quadratic_steps;
      }
    }
    EXPECT_GE(quadratic_steps, 1) << name;
  }
}

TEST(Newton, StructuredEliminationTakesTheDenseSteps) {
  // Same iteration, different linear algebra: the iterates agree to round-off.
  for (bool axial : {false, true}) {
    const Solved s = bent_equilibrium(axial);
    ForwardEquilibrium p(s.model, s.u, s.load);
    Eigen::VectorXd xs = perturbed(s.x, 0.02), xd = xs;
    const SolveReport a = make_forward_backend("newton")->solve(p, &xs);
    const SolveReport b = make_forward_backend("newton-dense")->solve(p, &xd);
    ASSERT_TRUE(a.converged() && b.converged());
    ASSERT_EQ(a.history.size(), b.history.size());
    for (size_t k = 0; k + 1 < a.history.size(); ++k)
      EXPECT_NEAR(a.history[k].residual_inf, b.history[k].residual_inf, 1e-9 + 1e-6 * b.history[k].residual_inf);
    EXPECT_LT((xs - xd).lpNorm<Eigen::Infinity>(), 1e-9);
  }
}

TEST(Newton, AnswersAtTheSingularStraightConfiguration) {
  // Home: the Newton matrix is singular (undetermined axial forces). From a
  // perturbed start the minimum-norm steps still converge, and say so.
  Model m = default_model();
  Inputs u;
  u << -0.04, 0, 0, 0, 0.04, 0;
  ForwardEquilibrium p(m, u, Wrench::Zero());
  Eigen::VectorXd x = p.straight_state(Pose(0.001, 0.249, 0.002));
  for (const char* name : {"newton", "newton-dense"}) {
    Eigen::VectorXd xi = x;
    const SolveReport rep = make_forward_backend(name)->solve(p, &xi);
    ASSERT_TRUE(rep.converged()) << name << ": " << rep.message;
    bool minimum_norm = false;
    for (const auto& h : rep.history) minimum_norm |= h.minimum_norm;
    EXPECT_TRUE(minimum_norm) << name;
    EXPECT_NEAR(xi(p.layout().pose() + 1), 0.25, 1e-9);
    EXPECT_FALSE(analyze_forward_state(p, xi).wrenches_unique);
  }
}

TEST(Newton, RefusesInvalidOptionsNamingThem) {
  NewtonOptions o;
  o.max_iterations = 0;
  std::string why;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("max_iterations"), std::string::npos);
  o = NewtonOptions();
  o.residual_tolerance = -1;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("residual_tolerance"), std::string::npos);
  const Solved s = bent_equilibrium();
  ForwardEquilibrium p(s.model, s.u, s.load);
  ForwardResidual res(p);
  DenseNewtonSystem sys(res, 1e-12);
  Eigen::VectorXd x = s.x;
  const SolveReport rep = newton_solve(sys, o, &x);
  EXPECT_EQ(rep.status, SolveStatus::kInvalidOptions);
}

TEST(Newton, IterationLimitIsAFailureNotAnAnswer) {
  const Solved s = bent_equilibrium();
  ForwardEquilibrium p(s.model, s.u, s.load);
  ForwardBackendOptions o;
  o.max_iterations = 1;
  Eigen::VectorXd x = perturbed(s.x, 0.2);
  const SolveReport rep = make_forward_backend("newton", o)->solve(p, &x);
  EXPECT_EQ(rep.status, SolveStatus::kIterationLimit);
  EXPECT_NE(rep.message.find("1 iterations"), std::string::npos) << rep.message;
}

}  // namespace
}  // namespace ppcm

namespace ppcm {
namespace {

// The unblocked LU of the small reduced systems against Eigen's, on
// matrices with the KKT systems' zero blocks: the solutions agree to
// round-off (residuals below 1e-12 relative for these condition numbers,
// ~1e3), and a matrix with a zero column has pivot ratio 0.
template <int N>
void check_small_lu(unsigned seed) {
  std::srand(seed);
  Eigen::Matrix<double, N, N> A = Eigen::Matrix<double, N, N>::Random();
  A.topLeftCorner(N / 3, N / 3).setZero();  // a zero block, as in a KKT matrix
  A.diagonal().array() += 3.0;
  const Eigen::Matrix<double, N, 1> b = Eigen::Matrix<double, N, 1>::Random();
  SmallLu<N> lu;
  lu.compute(A);
  const Eigen::Matrix<double, N, 1> x = lu.solve(b);
  const Eigen::Matrix<double, N, 1> reference = A.partialPivLu().solve(b);
  EXPECT_LT((A * x - b).norm(), 1e-12 * b.norm() * A.norm());
  EXPECT_LT((x - reference).norm(), 1e-10 * reference.norm());
  EXPECT_GT(lu.pivot_ratio(), 0.0);
  A.col(N / 2).setZero();
  lu.compute(A);
  EXPECT_EQ(lu.pivot_ratio(), 0.0);
}

TEST(SmallLu, SolvesLikeEigensPartialPivLu) {
  for (unsigned seed : {1u, 2u, 3u}) {
    check_small_lu<12>(seed);
    check_small_lu<27>(seed);
  }
}

}  // namespace
}  // namespace ppcm

namespace ppcm {
namespace {

// A reduced forward system with the arrowhead's zero blocks: limb blocks D_j
// that are stiff along one direction (condition ~1e5, as a strip's tip
// compliance), pose columns P_j, platform rows -I and E.
ArrowheadSolve::Matrix arrowhead_system(unsigned seed, double stiff_ratio) {
  std::srand(seed);
  ArrowheadSolve::Matrix A = ArrowheadSolve::Matrix::Zero();
  for (int j = 0; j < 3; ++j) {
    const Eigen::Matrix3d Q = Eigen::Matrix3d::Random().householderQr().householderQ();
    A.block<3, 3>(3 * j, 3 * j) = Q * Eigen::Vector3d(1.0, 0.3, stiff_ratio).asDiagonal() * Q.transpose();
    A.block<3, 3>(3 * j, 9) = Eigen::Matrix3d::Random();
    A.block<3, 3>(9, 3 * j) = -Eigen::Matrix3d::Identity();
  }
  A.block<3, 3>(9, 9) = 0.1 * Eigen::Matrix3d::Random();
  return A;
}

TEST(ArrowheadSolve, AgreesWithLuWithinItsBackwardError) {
  // Limb blocks from a strip-like 1e-5 to a contrived 1e-11 stiffness ratio:
  // the plain elimination's backward error grows to ~1e-6 at 1e-11, and the
  // refinement brings every one of these to round-off.
  for (double ratio : {1e-5, 1e-8, 1e-11})
    for (unsigned seed : {1u, 2u, 3u, 4u}) {
      const ArrowheadSolve::Matrix A = arrowhead_system(seed, ratio);
      const ArrowheadSolve::Vector b = ArrowheadSolve::Vector::Random();
      ArrowheadSolve solve;
      ArrowheadSolve::Vector x;
      ASSERT_TRUE(solve.solve(A, b, &x)) << ratio << " " << seed;
      EXPECT_LE(ArrowheadSolve::componentwise_backward_error(A, b, x), ArrowheadSolve::kBackwardError);
      // Forward error <= cond(A) x backward error (normwise, up to a factor
      // of the size): 12 cond(A) 1e-12 bounds it; the reference's own error
      // is ~eps cond(A). Measured <= 3e-14 relative, cond(A) <= 5e3.
      const Eigen::JacobiSVD<ArrowheadSolve::Matrix> svd(A);
      const double cond = svd.singularValues()(0) / svd.singularValues()(11);
      const ArrowheadSolve::Vector reference = A.fullPivLu().solve(b);
      EXPECT_LT((x - reference).norm(), 12 * cond * ArrowheadSolve::kBackwardError * reference.norm())
          << ratio << " " << seed << " cond " << cond;
    }
}

TEST(ArrowheadSolve, RefusesASingularLimbBlock) {
  // Straight inextensible strips: a limb block singular along the strip.
  ArrowheadSolve::Matrix A = arrowhead_system(5, 0.0);
  const ArrowheadSolve::Vector b = ArrowheadSolve::Vector::Random();
  ArrowheadSolve solve;
  ArrowheadSolve::Vector x;
  EXPECT_FALSE(solve.solve(A, b, &x));
}

TEST(ArrowheadSolve, RefusesASingularSchurComplement) {
  // Bent strips (regular D_j) and A singular: E chosen so that
  // S = E + sum_j D_j^-1 P_j has rank 2. S then carries the D_j's rounding
  // (~1e-11), which a small backward error would not reveal: the solve
  // must leave A to the 12 x 12 LU and its minimum-norm step.
  for (unsigned seed : {7u, 8u}) {
    ArrowheadSolve::Matrix A = arrowhead_system(seed, 1e-5);
    Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
    for (int j = 0; j < 3; ++j)
      sum += A.block<3, 3>(3 * j, 3 * j).fullPivLu().solve(A.block<3, 3>(3 * j, 9));
    Eigen::Matrix3d singular = Eigen::Matrix3d::Random();
    singular.col(2) = singular.col(0) + singular.col(1);
    A.block<3, 3>(9, 9) = singular - sum;
    const ArrowheadSolve::Vector b = ArrowheadSolve::Vector::Random();
    ArrowheadSolve solve;
    ArrowheadSolve::Vector x;
    EXPECT_FALSE(solve.solve(A, b, &x)) << seed << ": |x| = " << x.norm();
  }
}

TEST(ArrowheadSolve, BackwardErrorIsTheComponentwiseOne) {
  // A = I, b = 1, x = (1 + d) 1: |A x - b| = d, |A||x| + |b| = 2 + d.
  const ArrowheadSolve::Matrix A = ArrowheadSolve::Matrix::Identity();
  const ArrowheadSolve::Vector b = ArrowheadSolve::Vector::Ones();
  const double d = 1e-6;
  // 1 + d is rounded by ~1e-16, 1e-10 of d.
  EXPECT_NEAR(ArrowheadSolve::componentwise_backward_error(A, b, (1 + d) * b), d / (2 + d), 1e-9 * d);
  EXPECT_EQ(ArrowheadSolve::componentwise_backward_error(A, b, b), 0.0);
  ArrowheadSolve::Vector x = b;
  x(3) = NAN;
  EXPECT_TRUE(std::isnan(ArrowheadSolve::componentwise_backward_error(A, b, x)));
}

}  // namespace
}  // namespace ppcm
