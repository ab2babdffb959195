// The Newton iteration itself: quadratic convergence (it needs K_J), the
// structured elimination against the dense reference, the singular straight
// configuration, and option checking.
#include <array>
#include <cmath>
#include <iostream>

#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "arrowhead_solve.hpp"  // solvers/newton: the structured step's block elimination
#include "energy_descent.hpp"   // solvers/newton: the saddle escape of the Newton backends
#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/start_guess.hpp"
#include "ppcm/problems/state_conversion.hpp"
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
  // Several right-hand sides at once: the vector solve column by column
  // (the same operations in the same order, up to the compiler's
  // contraction).
  const Eigen::Matrix<double, N, 3> B = Eigen::Matrix<double, N, 3>::Random();
  const Eigen::Matrix<double, N, 3> X = lu.solve(B);
  for (int c = 0; c < 3; ++c)
    EXPECT_LT((X.col(c) - lu.solve(Eigen::Matrix<double, N, 1>(B.col(c)))).norm(), 1e-14 * X.col(c).norm()) << c;
  EXPECT_LT((A * X - B).norm(), 1e-12 * B.norm() * A.norm());
  A.col(N / 2).setZero();
  lu.compute(A);
  EXPECT_EQ(lu.pivot_ratio(), 0.0);
}

TEST(SmallLu, SolvesLikeEigensPartialPivLu) {
  for (unsigned seed : {1u, 2u, 3u}) {
    check_small_lu<3>(seed);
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

namespace ppcm {
namespace {

// The energy descent's O(n) step against its dense reference, from where
// plain Newton fails: the strips clamped at a guessed pose (Newton stalls
// there, see `ppcm forward --guess-pose`), and the straight column past
// its sway buckling load (a saddle: zero gradient, negative curvature).
TEST(EnergyDescent, TheStructuredStepReachesTheDenseStepsMinimum) {
  for (int n : {20, 60}) {
    SCOPED_TRACE("n " + std::to_string(n));
    Model m = default_model();
    m.discretization.segments = n;
    Inputs u;
    u << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2;
    const ForwardEquilibrium problem(m, u, Wrench::Zero());
    const Eigen::VectorXd start = guess_state(problem, Pose(0, 0.2, 0));
    Eigen::VectorXd xs = start, xd = start;
    const EnergyDescentOutcome s = energy_descent(problem, &xs, 200);
    const EnergyDescentOutcome d = energy_descent(problem, &xd, 200, {}, AnalysisMethod::kDense);
    EXPECT_TRUE(s.reached_minimum) << s.message;
    std::cout << "[descent] n = " << n << ": " << s.message << "; dense: " << d.message << "\n";
    EXPECT_TRUE(d.reached_minimum) << d.message;
    EXPECT_EQ(s.dense_steps, 0);
    EXPECT_EQ(d.dense_steps, d.iterations + 1);  // the last: the check that ends it
    // The same minimum: where every curvature is above the floor both take
    // the same Newton step, and the descent's last steps are of that kind.
    // Its end is within the gradient tolerance (1e-7 N m) of the minimum:
    // the poses agree to about that over the stiffness (~1 N m/rad).
    const ForwardLayout& L = problem.layout();
    EXPECT_LE((xs.segment<3>(L.pose()) - xd.segment<3>(L.pose())).lpNorm<Eigen::Infinity>(), 1e-6);
    EXPECT_NEAR(s.energy, d.energy, 1e-12 * std::abs(d.energy) + 1e-13);
    // And a minimum indeed: Newton from there converges to a stable equilibrium.
    auto newton = make_forward_backend("newton");
    ASSERT_TRUE(newton->solve(problem, &xs).converged());
    EXPECT_TRUE(analyze_forward_state(problem, xs).stable);
  }
}

// The default model at home under 15 N down: past the three strips' sway
// buckling load (10.2 N), so that the straight state is an equilibrium but
// a saddle.
Model with_segments(int n) {
  Model m = default_model();
  m.discretization.segments = n;
  return m;
}
struct BuckledColumn {
  explicit BuckledColumn(int n)
      : model(with_segments(n)), home(straight_configuration(model)), problem(model, home.inputs, Wrench(0, -15, 0)) {}
  // The forward state with every strip swayed by `sway` rad in all (a half
  // cosine along it), the pose at home; 0: straight.
  Eigen::VectorXd swayed(double sway) const {
    const int np = problem.layout().np;
    Eigen::VectorXd z = Eigen::VectorXd::Zero(3 * np + 3);
    z.tail<3>() = home.pose;
    for (int j = 0; j < kNumLimbs; ++j)
      for (int i = 0; i < np; ++i) z(j * np + i) = sway / np * std::cos(M_PI * (i + 0.5) / np);
    return forward_state(problem, z, Multipliers::Zero());
  }
  Model model;
  StraightConfiguration home;
  ForwardEquilibrium problem;
};

TEST(EnergyDescent, LeavesTheSaddleOfABuckledColumnAlongItsCriticalMode) {
  for (int n : {20, 60}) {
    SCOPED_TRACE("n " + std::to_string(n));
    const BuckledColumn column(n);
    const ForwardEquilibrium& problem = column.problem;
    const Eigen::VectorXd straight = column.swayed(0.0);
    // Near the saddle (the joints swayed a little): a gradient and negative
    // curvature, where the structured step is shifted and the dense one
    // mirrors the negative eigenvalue. Both descend to the same side.
    const Eigen::VectorXd near = column.swayed(2e-3);
    std::array<Eigen::VectorXd, 2> ends;
    std::array<double, 2> energies{};
    for (int k = 0; k < 2; ++k) {
      ends[k] = near;
      const EnergyDescentOutcome out = energy_descent(problem, &ends[k], 200, {}, k == 0 ? AnalysisMethod::kAutomatic : AnalysisMethod::kDense);
      std::cout << "[descent] n = " << n << (k ? ", dense" : "") << ", near the saddle: " << out.message << "\n";
      EXPECT_TRUE(out.reached_minimum) << out.message;
      // The strips are nearly straight here (a few mrad): the structured
      // step must still apply (its graded M_j and P, see reduced_energy_hessian.cpp).
      if (k == 0) EXPECT_EQ(out.dense_steps, 0);
      energies[k] = out.energy;
    }
    EXPECT_LE((ends[0].segment<3>(problem.layout().pose()) - ends[1].segment<3>(problem.layout().pose())).lpNorm<Eigen::Infinity>(), 1e-6);
    EXPECT_NEAR(energies[0], energies[1], 1e-12 * std::abs(energies[1]));
    // From the saddle itself: the critical mode, both ways. Its sign is
    // the eigensolver's, so the two methods may sway to opposite sides;
    // the model is mirror-symmetric at home (the minima then have the same
    // energy and mirrored poses).
    std::array<Pose, 2> swayed;
    for (int k = 0; k < 2; ++k) {
      const AnalysisMethod method = k == 0 ? AnalysisMethod::kAutomatic : AnalysisMethod::kDense;
      Eigen::VectorXd x = straight;
      const EnergyDescentOutcome out = energy_descent(problem, &x, 200, {}, method);
      EXPECT_TRUE(out.reached_minimum) << out.message;
      std::cout << "[descent] n = " << n << (k ? ", dense: " : ": ") << out.message << "\n";
      EXPECT_NE(out.message.find("left a saddle"), std::string::npos) << out.message;
      if (k == 0) EXPECT_EQ(out.dense_steps, 0);
      energies[k] = out.energy;
      auto newton = make_forward_backend("newton");
      ASSERT_TRUE(newton->solve(problem, &x).converged());
      const EquilibriumAnalysis a = analyze_forward_state(problem, x);
      EXPECT_TRUE(a.stable);
      swayed[k] = x.segment<3>(problem.layout().pose());
      EXPECT_GT(std::abs(swayed[k](0)), 1e-3);  // swayed sideways [m]
    }
    EXPECT_NEAR(energies[0], energies[1], 1e-12 * std::abs(energies[1]));
    const Pose mirrored(-swayed[1](0), swayed[1](1), -swayed[1](2));
    EXPECT_LE(std::min((swayed[0] - swayed[1]).lpNorm<Eigen::Infinity>(), (swayed[0] - mirrored).lpNorm<Eigen::Infinity>()), 1e-6);
  }
}

// With axial joints (EA/l about 5e7 EI/l) the descent from the straight
// saddle under 15 N reaches the minimum the inextensible model's reaches,
// barely moved, in about as many steps. Before the restoration was
// weighted by the stiffnesses it stretched the strips by each step's
// closure error, every step of useful size was refused, and 200 steps
// ended at V = 2.14 J, short of the minimum (0.862 J).
TEST(EnergyDescent, AxialJointsDescendAsTheInextensibleOnes) {
  std::array<Pose, 2> minimum;
  std::array<int, 2> iterations{};
  std::array<double, 2> energy{};
  for (int axial = 0; axial < 2; ++axial) {
    Model m = default_model();
    m.discretization.axial_compliance = axial == 1;
    const StraightConfiguration home = straight_configuration(m);
    const ForwardEquilibrium problem(m, home.inputs, Wrench(0, -15, 0));
    // The straight, compressed state: an equilibrium, a saddle.
    Eigen::VectorXd x = problem.straight_state(home.pose);
    ASSERT_TRUE(make_forward_backend("newton")->solve(problem, &x).converged());
    ASSERT_FALSE(analyze_forward_state(problem, x).stable);
    const EnergyDescentOutcome out = energy_descent(problem, &x, 200);
    std::cout << "[descent] axial " << axial << ": " << out.message << "\n";
    ASSERT_TRUE(out.reached_minimum) << out.message;
    ASSERT_TRUE(make_forward_backend("newton")->solve(problem, &x).converged());
    EXPECT_TRUE(analyze_forward_state(problem, x).stable);
    minimum[axial] = x.segment<3>(problem.layout().pose());
    iterations[axial] = out.iterations;
    energy[axial] = out.energy;
  }
  // Measured: 8 steps each, the energies 3e-5 apart relative (the strips
  // stretched by the load). The steps: about as many (twice and 5 more
  // leaves room for a few refused steps; the old restoration used all
  // 200). The poses: within 1e-4, either mirror image.
  EXPECT_LE(iterations[1], 2 * iterations[0] + 5);
  const Pose mirrored(-minimum[0](0), minimum[0](1), -minimum[0](2));
  EXPECT_LE(std::min((minimum[1] - minimum[0]).lpNorm<Eigen::Infinity>(), (minimum[1] - mirrored).lpNorm<Eigen::Infinity>()),
            1e-4);
  EXPECT_NEAR(energy[1], energy[0], 1e-3 * energy[0]);
}

// Three nearly straight, nearly parallel strips (home, bent by 1e-7 rad):
// the structured step would drop a rank of the closure, so the dense one
// is taken; above 1000 unknowns it is not, and the structured one takes
// them as straight all the same.
TEST(EnergyDescent, NearlyParallelStripsTakeTheDenseStepUpToItsLimitThenTheStraightOne) {
  for (int n : {20, 400}) {
    SCOPED_TRACE("n " + std::to_string(n));
    const BuckledColumn column(n);
    const ForwardEquilibrium& problem = column.problem;
    Eigen::VectorXd x = column.swayed(1e-7);
    const EnergyDescentOutcome out = energy_descent(problem, &x, 200);
    std::cout << "[descent] n = " << n << ", nearly parallel: " << out.message << "\n";
    if (n == 20) {
      EXPECT_GT(out.dense_steps, 0);
      EXPECT_TRUE(out.reached_minimum) << out.message;
    } else {
      EXPECT_EQ(out.dense_steps, 0);
      EXPECT_TRUE(out.reached_minimum) << out.message;
    }
    // A minimum indeed: Newton from there converges to a stable, swayed equilibrium.
    auto newton = make_forward_backend("newton");
    ASSERT_TRUE(newton->solve(problem, &x).converged());
    EXPECT_TRUE(analyze_forward_state(problem, x).stable);
    EXPECT_GT(std::abs(x(problem.layout().pose())), 1e-3);
  }
}

}  // namespace
}  // namespace ppcm
