// The "ipopt" backend (the energy form under Ipopt) against the reference
// "newton-dense" on the residual form, and the exact Lagrangian Hessian it
// hands to Ipopt against finite differences.
//
// Debian's Ipopt runs MUMPS, which is not thread-safe: every solve here runs
// on the test's own thread, one after another.
#include <gtest/gtest.h>

#include "test_equilibria.hpp"

#include "finite_differences.hpp"

#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/LU>

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/problems/state_conversion.hpp"
#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm {
namespace {

Model model_with(int segments, bool axial) {
  Model m = default_model();
  m.discretization.segments = segments;
  m.discretization.axial_compliance = axial;
  return m;
}

// The loaded, bent case of the tool's example: all three strips bent, the
// limb order changed, a load with a moment.
Inputs bent_inputs() { return (Inputs() << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2).finished(); }
Wrench bent_load() { return Wrench(1.0, -2.0, 0.05); }

Eigen::VectorXd wrenches(const ForwardEquilibrium& p, const Eigen::VectorXd& x) {
  return x.segment(p.layout().wrench(0), 9);
}
Pose pose_of(const ForwardEquilibrium& p, const Eigen::VectorXd& x) { return x.segment<3>(p.layout().pose()); }

double forward_residual(const ForwardEquilibrium& p, const Eigen::VectorXd& x) {
  ForwardData data = p.make_data();
  Eigen::VectorXd r;
  EXPECT_TRUE(p.evaluate(x, &r, nullptr, data));
  return r.lpNorm<Eigen::Infinity>();
}

// The bound on how far two states that both pass the residual test can lie
// apart: |x_a - x_b|_inf <= |J^-1|_inf (|r_a|_inf + |r_b|_inf), to first order,
// with J the forward Jacobian at the reference (regular away from home).
double agreement_bound(const ForwardEquilibrium& p, const Eigen::VectorXd& x, double tol) {
  ForwardData data = p.make_data();
  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  p.evaluate(x, &r, &J, data);
  const Eigen::MatrixXd Jinv = J.inverse();
  return Jinv.cwiseAbs().rowwise().sum().maxCoeff() * 2.0 * tol;
}

// The reference solver: newton-dense, except with the axial compliance, where
// its dense LU stalls at |r|_inf ~ 2e-10 (the axial rows carry EA/l ~ 8e7 N/m)
// and the structured "newton" (which newton-dense is tested against) is used.
std::string reference_solver(const Model& m) {
  return m.discretization.axial_compliance ? "newton" : "newton-dense";
}

// The reference equilibrium, by continuation from the straight state.
void reference_equilibrium(const Model& m, const Inputs& u, const Wrench& load, Eigen::VectorXd* x) {
  ForwardSolveOptions opt;
  opt.solver = reference_solver(m);
  const ForwardResult r = solve_forward(m, u, load, opt);
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  *x = r.state;
}

void expect_same_equilibrium(const ForwardEquilibrium& p, const Eigen::VectorXd& got, const Eigen::VectorXd& want,
                             double tol) {
  const double bound = agreement_bound(p, want, tol);
  EXPECT_LT((pose_of(p, got) - pose_of(p, want)).lpNorm<Eigen::Infinity>(), bound);
  EXPECT_LT((wrenches(p, got) - wrenches(p, want)).lpNorm<Eigen::Infinity>(), bound);
  EXPECT_LT((got - want).lpNorm<Eigen::Infinity>(), bound);
}

// ---------------------------------------------------------------------------
// The Lagrangian Hessian Ipopt receives (hessian_limb_block and
// hessian_pose_block, assembled by lagrangian_hessian) is the derivative of
// the Lagrangian gradient sigma grad V - A^T lambda; the blocks the backend
// leaves out of its sparsity (between limbs, between joints and pose) are zero.
class LagrangianHessian : public ::testing::TestWithParam<bool> {};

TEST_P(LagrangianHessian, MatchesFiniteDifferencesOfTheGradientAtABentConfiguration) {
  const Model m = model_with(8, GetParam());
  const EnergyEquilibrium problem(m, bent_inputs(), bent_load());
  const EnergyLayout& L = problem.layout();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  // Bent strips (0.1 rad per joint) and, with the axial compliance, axial
  // joint values of the size a 2 N force gives (EA/l ~ 3e7 N/m): larger ones
  // would only swamp the finite differences with the rounding of EA/l x.
  Eigen::VectorXd x = Eigen::VectorXd::Zero(L.size());
  for (int j = 0; j < kNumLimbs; ++j)
    for (int i = 0; i < L.np; ++i) {
      const bool axial = problem.chain(j).types[LimbChain::kNumActuated + i] == JointType::kPrismatic;
      x(L.theta(j) + i) = (axial ? 1e-6 : 0.1) * uni(rng);
    }
  x.tail<3>() << 0.01, 0.22, 0.15;
  Multipliers lambda;
  for (int i = 0; i < 9; ++i) lambda(i) = 2.0 * uni(rng);
  const double sigma = 0.7;

  EnergyData data = problem.make_data();
  auto lagrangian_gradient = [&](const Eigen::VectorXd& xv) {
    Eigen::VectorXd g, c;
    Eigen::MatrixXd A;
    problem.energy_gradient(xv, &g);
    EXPECT_TRUE(problem.evaluate_constraints(xv, &c, data));
    problem.constraint_jacobian(data, &A);
    return Eigen::VectorXd(sigma * g - A.transpose() * lambda);
  };
  Eigen::MatrixXd H;
  EXPECT_TRUE(problem.evaluate_constraints(x, nullptr, data));
  problem.lagrangian_hessian(x, lambda, sigma, data, &H);

  // Central differences: truncation ~h^2 |d^3 L| and rounding ~1e-16 |dL|/h,
  // both near 1e-10 for h = 1e-5 with the bending entries O(1) (K = EI/l ~
  // 0.7 N m, lambda . d2c ~ 2 N x 0.25 m); checked entry by entry against
  // 1e-7 (1 + |H_ij|), which also covers the axial EA/l ~ 3e7 on the diagonal.
  const Eigen::MatrixXd fd = testing_support::central_difference(lagrangian_gradient, x, 1e-5);
  EXPECT_LT(((H - fd).array().abs() / (1.0 + H.array().abs())).maxCoeff(), 1e-7);
  EXPECT_LT((H - H.transpose()).lpNorm<Eigen::Infinity>(), 1e-12 * H.lpNorm<Eigen::Infinity>());
  // The sparsity the backend declares: everything outside the limb blocks and
  // the pose block is zero (to the finite-difference accuracy).
  Eigen::MatrixXd outside = fd;
  for (int j = 0; j < kNumLimbs; ++j) outside.block(L.theta(j), L.theta(j), L.np, L.np).setZero();
  outside.block<3, 3>(L.pose(), L.pose()).setZero();
  EXPECT_LT(outside.lpNorm<Eigen::Infinity>(), 1e-7);
}

INSTANTIATE_TEST_SUITE_P(AxialCompliance, LagrangianHessian, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "on" : "off"; });

// ---------------------------------------------------------------------------
// Solves against newton-dense, with and without the axial compliance.
class IpoptAgainstNewton : public ::testing::TestWithParam<bool> {
 protected:
  Model model() const { return model_with(20, GetParam()); }
};

TEST_P(IpoptAgainstNewton, FromAPerturbedEquilibriumReachesTheSameEquilibrium) {
  const Model m = model();
  const ForwardEquilibrium problem(m, bent_inputs(), bent_load());
  Eigen::VectorXd want;
  ASSERT_NO_FATAL_FAILURE(reference_equilibrium(m, bent_inputs(), bent_load(), &want));
  ASSERT_LT(forward_residual(problem, want), 1e-10);

  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  Eigen::VectorXd x = want;
  for (int i = 0; i < x.size(); ++i) x(i) += 1e-3 * noise(rng);  // joints, wrenches (warm start), pose
  const auto backend = make_forward_backend("ipopt");
  ASSERT_EQ(backend->name(), "ipopt");
  const SolveReport rep = backend->solve(problem, &x);
  ASSERT_TRUE(rep.converged()) << rep.message;
  EXPECT_EQ(rep.solver, "ipopt");
  EXPECT_LE(rep.residual_inf, 1e-10);
  EXPECT_NEAR(forward_residual(problem, x), rep.residual_inf, 1e-15);
  // With the exact Hessian, Newton's quadratic convergence from 1e-3 off: 3
  // iterations measured (the Hessian with the multipliers' sign flipped
  // takes 70 and more and does not reach 1e-10).
  EXPECT_GT(rep.iterations, 0);
  EXPECT_LE(rep.iterations, 5);
  EXPECT_EQ(static_cast<int>(rep.history.size()), rep.iterations);
  EXPECT_LT(rep.history.back().residual_inf, 1e-10);
  EXPECT_GT(rep.time_s, 0.0);
  expect_same_equilibrium(problem, x, want, 1e-10);
}

TEST_P(IpoptAgainstNewton, FromTheArcGuessReachesTheEquilibriumNewtonReaches) {
  const Model m = model();
  const ForwardEquilibrium problem(m, bent_inputs(), bent_load());
  Eigen::VectorXd want;
  ASSERT_NO_FATAL_FAILURE(reference_equilibrium(m, bent_inputs(), bent_load(), &want));
  // The arc guess at the equilibrium's pose: strips of constant curvature, no wrenches.
  const Pose guess = pose_of(problem, want);

  Eigen::VectorXd x_newton = guess_state(problem, guess);
  const SolveReport rn = make_forward_backend(reference_solver(m))->solve(problem, &x_newton);
  ASSERT_TRUE(rn.converged()) << rn.message;
  Eigen::VectorXd x = guess_state(problem, guess);
  const SolveReport rep = make_forward_backend("ipopt")->solve(problem, &x);
  ASSERT_TRUE(rep.converged()) << rep.message;
  expect_same_equilibrium(problem, x, x_newton, 1e-10);
  expect_same_equilibrium(problem, x, want, 1e-10);
}

// Ipopt minimises the energy, so from an arc guess 5 mm / 0.05 rad off it
// still lands on the stable equilibrium (from there Newton on the residual
// converges to an unstable one, of higher energy: 0.572 J against 0.559 J).
TEST_P(IpoptAgainstNewton, FromAnOffsetArcGuessReachesTheStableEquilibrium) {
  const Model m = model();
  const ForwardEquilibrium problem(m, bent_inputs(), bent_load());
  Eigen::VectorXd want;
  ASSERT_NO_FATAL_FAILURE(reference_equilibrium(m, bent_inputs(), bent_load(), &want));
  Eigen::VectorXd x = guess_state(problem, pose_of(problem, want) + Pose(0.005, -0.005, 0.05));
  const SolveReport rep = make_forward_backend("ipopt")->solve(problem, &x);
  ASSERT_TRUE(rep.converged()) << rep.message;
  expect_same_equilibrium(problem, x, want, 1e-10);
  EXPECT_TRUE(analyze_forward_state(problem, x).stable);
}

TEST_P(IpoptAgainstNewton, ContinuationFromTheStraightStateMatchesNewton) {
  const Model m = model();
  ForwardSolveOptions opt;
  opt.solver = "ipopt";
  const ForwardResult r = solve_forward(m, bent_inputs(), bent_load(), opt);
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  EXPECT_EQ(r.report.solver, "ipopt");
  EXPECT_TRUE(r.analysis.stable);
  EXPECT_GT(r.continuation_steps, 0);
  const ForwardEquilibrium problem(m, bent_inputs(), bent_load());
  EXPECT_LE(forward_residual(problem, r.state), 1e-10);
  Eigen::VectorXd want;
  ASSERT_NO_FATAL_FAILURE(reference_equilibrium(m, bent_inputs(), bent_load(), &want));
  expect_same_equilibrium(problem, r.state, want, 1e-10);
}

INSTANTIATE_TEST_SUITE_P(AxialCompliance, IpoptAgainstNewton, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "on" : "off"; });

// ---------------------------------------------------------------------------

// Home, unloaded: the straight state is the equilibrium, but the axial forces
// (the multipliers) are not determined there (docs/model.md §14). Ipopt must still
// answer, with the straight pose and no self-stress: a self-stress would
// change the lateral compliance, which must be newton-dense's and
// L^3 / (3 * 12 EI) (docs/model.md §15) to the discretisation error.
TEST(IpoptBackend, AnswersAtTheSingularHomeConfigurationWithoutSelfStress) {
  const Model m = default_model();
  const Inputs home = (Inputs() << -0.04, 0.0, 0.0, 0.0, 0.04, 0.0).finished();
  ForwardSolveOptions opt;
  opt.solver = "ipopt";
  const ForwardResult r = solve_forward(m, home, Wrench::Zero(), opt);
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  const ForwardEquilibrium problem(m, home, Wrench::Zero());
  EXPECT_LT((pose_of(problem, r.state) - Pose(0.0, 0.25, 0.0)).lpNorm<Eigen::Infinity>(), 1e-9);
  EXPECT_LE(forward_residual(problem, r.state), 1e-10);
  EXPECT_FALSE(r.analysis.wrenches_unique);
  // Wrenches of the size of the residual (1e-10): no self-stress.
  EXPECT_LT(wrenches(problem, r.state).lpNorm<Eigen::Infinity>(), 1e-9);

  opt.solver = "newton-dense";
  const ForwardResult rn = solve_forward(m, home, Wrench::Zero(), opt);
  ASSERT_TRUE(rn.report.converged()) << rn.report.message;
  const double c_xx = r.analysis.compliance(0, 0);
  // Both compliances come from the same analysis at states 1e-10 apart.
  EXPECT_NEAR(c_xx, rn.analysis.compliance(0, 0), 1e-8 * c_xx);
  const double EI = m.strips[0].bending_stiffness(), L = m.strips[0].length;
  // The n-R model approaches the beam as O(1/n^2): 0.25 % at n = 20.
  EXPECT_NEAR(c_xx * 3 * 12 * EI / (L * L * L), 1.0, 5e-3);
}

// A platform weight and a moment at home: the strips stay straight and the
// platform does not move (the inextensible strips take it axially), and the
// axial forces are not determined. The backend answers with the least-norm
// ones: the weight shared equally, the moment by a force pair on the outer
// strips, f = mz / (a3 - a1) (before its second run, Ipopt left the outer
// strips near their buckling load, ~13.4 N).
TEST(IpoptBackend, SharesAnAxialLoadAtHomeByLeastNorm) {
  const Model m = default_model();
  const Inputs home = (Inputs() << -0.04, 0.0, 0.0, 0.0, 0.04, 0.0).finished();
  const double fy = -3.0, mz = 0.01;
  ForwardSolveOptions opt;
  opt.solver = "ipopt";
  const ForwardResult r = solve_forward(m, home, Wrench(0.0, fy, mz), opt);
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  const ForwardEquilibrium problem(m, home, Wrench(0.0, fy, mz));
  EXPECT_LT((pose_of(problem, r.state) - Pose(0.0, 0.25, 0.0)).lpNorm<Eigen::Infinity>(), 1e-9);
  EXPECT_FALSE(r.analysis.wrenches_unique);
  const Multipliers w = tip_multipliers(problem, r.state);  // the platform's wrench on each tip
  const double pair = mz / (m.attachments[2].x() - m.attachments[0].x());
  // Wrenches within 1e-9 N: the residual (1e-10) over the least singular
  // value kept in the least-norm solution (~0.05).
  EXPECT_NEAR(w(1), fy / 3 - pair, 1e-9);
  EXPECT_NEAR(w(4), fy / 3, 1e-9);
  EXPECT_NEAR(w(7), fy / 3 + pair, 1e-9);
  for (int j = 0; j < kNumLimbs; ++j) {
    EXPECT_NEAR(w(3 * j), 0.0, 1e-9);
    EXPECT_NEAR(w(3 * j + 2), 0.0, 1e-9);
  }
  EXPECT_TRUE(r.analysis.stable);
}

// A small lateral load at home: the platform moves by f / K_xx with
// K_xx = 3 * 12 EI / L^3 (docs/model.md §15), to first order in the load.
TEST(IpoptBackend, LateralStiffnessAtHome) {
  const Model m = default_model();
  const Inputs home = (Inputs() << -0.04, 0.0, 0.0, 0.0, 0.04, 0.0).finished();
  const double fx = 1e-3;  // N: x = 2e-5 m, the nonlinear correction is ~(x/L)^2 relative
  const ForwardEquilibrium problem(m, home, Wrench(fx, 0.0, 0.0));
  Eigen::VectorXd x = problem.straight_state(Pose(0.0, 0.25, 0.0));
  const SolveReport rep = make_forward_backend("ipopt")->solve(problem, &x);
  ASSERT_TRUE(rep.converged()) << rep.message;
  const double EI = m.strips[0].bending_stiffness(), L = m.strips[0].length;
  const double k_xx = 3 * 12 * EI / (L * L * L);
  // The n-R model approaches the beam as O(1/n^2): a few 1e-3 at n = 20.
  EXPECT_NEAR(x(problem.layout().pose()) * k_xx / fx, 1.0, 5e-3);
}

TEST(IpoptBackend, TooFewIterationsFromAFarStartIsReportedAsNotConverged) {
  const Model m = default_model();
  const ForwardEquilibrium problem(m, bent_inputs(), bent_load());
  ForwardBackendOptions o;
  o.max_iterations = 2;
  Eigen::VectorXd x = guess_state(problem, Pose(0.05, 0.15, -0.5));
  const SolveReport rep = make_forward_backend("ipopt", o)->solve(problem, &x);
  EXPECT_FALSE(rep.converged());
  EXPECT_EQ(rep.status, SolveStatus::kIterationLimit) << rep.message;
  EXPECT_NE(rep.message.find("Maximum_Iterations_Exceeded"), std::string::npos) << rep.message;
  EXPECT_GT(rep.residual_inf, 1e-10);
  EXPECT_LE(rep.iterations, 2);
}

// A tolerance below the rounding of the residual (its rows are O(1), so
// |r|_inf cannot go much below 1e-16): Ipopt stops without reaching it and
// the solve must say so, not claim convergence.
TEST(IpoptBackend, AnUnreachableToleranceIsReportedAsNotConverged) {
  const Model m = default_model();
  const ForwardEquilibrium problem(m, bent_inputs(), bent_load());
  Eigen::VectorXd want;
  ASSERT_NO_FATAL_FAILURE(reference_equilibrium(m, bent_inputs(), bent_load(), &want));
  ForwardBackendOptions o;
  o.residual_tolerance = 1e-18;
  Eigen::VectorXd x = want;
  x.array() += 1e-4;
  const SolveReport rep = make_forward_backend("ipopt", o)->solve(problem, &x);
  EXPECT_FALSE(rep.converged());
  EXPECT_EQ(rep.status, SolveStatus::kNoProgress) << rep.message;
  EXPECT_NE(rep.message.find("Ipopt"), std::string::npos) << rep.message;
  EXPECT_GT(rep.residual_inf, 1e-18);
}

TEST(IpoptBackend, RefusesInvalidOptions) {
  const Model m = default_model();
  const ForwardEquilibrium problem(m, bent_inputs(), bent_load());
  ForwardBackendOptions o;
  o.residual_tolerance = 0.0;
  Eigen::VectorXd x = guess_state(problem, Pose(0.0, 0.22, 0.0));
  const SolveReport rep = make_forward_backend("ipopt", o)->solve(problem, &x);
  EXPECT_EQ(rep.status, SolveStatus::kInvalidOptions);
  EXPECT_NE(rep.message.find("residual_tolerance"), std::string::npos) << rep.message;
}

TEST(IpoptBackend, PrintsNothing) {
  const Model m = default_model();
  const ForwardEquilibrium problem(m, bent_inputs(), bent_load());
  Eigen::VectorXd x = guess_state(problem, Pose(0.0, 0.22, 0.1));
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  make_forward_backend("ipopt")->solve(problem, &x);
  const std::string out = ::testing::internal::GetCapturedStdout();
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "");
  EXPECT_EQ(err, "");
}

// ---------------------------------------------------------------------------
// `ipopt-warm`: one TNLP and Ipopt's set-up kept by the backend object
// (ReOptimizeTNLP, warm_start_same_structure) against `ipopt`, which builds
// them for every solve. The same interior-point iterations from the same
// start, so the same answers; only the set-up is saved.

using Equilibrium = test::InputsAndLoad;
std::vector<Equilibrium> equilibria() { return test::three_bent_equilibria(); }

// Both answers pass |r|_inf <= 1e-10 and come from the same iterations:
// they differ by the roundoff of MUMPS' factorisations, far below the
// 2e-9 that the residual tolerance allows in the pose (the pose rows of J^-1
// are below 10 here). 1e-8: the pose of the other equilibria is
// millimetres away.
constexpr double kPoseAgreement = 1e-8;

class IpoptWarmAgainstIpopt : public ::testing::TestWithParam<std::tuple<int, bool>> {};

TEST_P(IpoptWarmAgainstIpopt, ReachesTheSameEquilibrium) {
  const auto& [segments, perturbed_start] = GetParam();
  const Model m = model_with(segments, false);
  const auto warm = make_forward_backend("ipopt-warm");  // kept across the equilibria
  ASSERT_EQ(warm->name(), "ipopt-warm");
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (const Equilibrium& e : equilibria()) {
    const ForwardEquilibrium problem(m, e.u, e.load);
    Eigen::VectorXd want;
    ASSERT_NO_FATAL_FAILURE(reference_equilibrium(m, e.u, e.load, &want));
    Eigen::VectorXd x0 = want;
    if (perturbed_start) {
      for (int i = 0; i < x0.size(); ++i) x0(i) += 1e-3 * noise(rng);  // a warm start, wrenches included
    } else {
      x0 = guess_state(problem, pose_of(problem, want));  // the arc guess: no wrenches
    }
    Eigen::VectorXd x_cold = x0, x = x0;
    const SolveReport cold = make_forward_backend("ipopt")->solve(problem, &x_cold);
    ASSERT_TRUE(cold.converged()) << cold.message;
    const SolveReport rep = warm->solve(problem, &x);
    ASSERT_TRUE(rep.converged()) << rep.message;
    EXPECT_EQ(rep.solver, "ipopt-warm");
    EXPECT_LE(rep.residual_inf, 1e-10);
    EXPECT_NEAR(forward_residual(problem, x), rep.residual_inf, 1e-15);
    EXPECT_EQ(rep.iterations, cold.iterations);
    EXPECT_EQ(static_cast<int>(rep.history.size()), rep.iterations);
    EXPECT_LT((pose_of(problem, x) - pose_of(problem, x_cold)).lpNorm<Eigen::Infinity>(), kPoseAgreement);
    EXPECT_LT((pose_of(problem, x) - pose_of(problem, want)).lpNorm<Eigen::Infinity>(), kPoseAgreement);
    expect_same_equilibrium(problem, x, x_cold, 1e-10);
  }
}

INSTANTIATE_TEST_SUITE_P(Equilibria, IpoptWarmAgainstIpopt,
                         ::testing::Combine(::testing::Values(10, 20), ::testing::Bool()),
                         [](const auto& info) {
                           return "n" + std::to_string(std::get<0>(info.param)) +
                                  (std::get<1>(info.param) ? "_Perturbed" : "_ArcGuess");
                         });

// Tracking: the inputs and load moved in 12 small steps, each solve from the
// last answer, with one reused `ipopt-warm` and with a fresh `ipopt` per
// step (the cold set-up): the same answers at every step. A size change in
// the middle (n = 10 -> 20 -> 10) makes the kept backend build a new TNLP.
TEST(IpoptWarm, ASequenceOfNearbySolvesGivesTheAnswersOfFreshColdSolves) {
  const auto warm = make_forward_backend("ipopt-warm");
  for (const int segments : {10, 20, 10}) {
    const Model m = model_with(segments, false);
    Eigen::VectorXd x_warm, x_cold;
    ASSERT_NO_FATAL_FAILURE(reference_equilibrium(m, bent_inputs(), bent_load(), &x_warm));
    x_cold = x_warm;
    for (int k = 1; k <= 12; ++k) {
      Inputs u = bent_inputs();
      u(1) += 0.005 * k;   // psi_1
      u(2) += 0.001 * k;   // q_2
      u(5) -= 0.004 * k;   // psi_3
      const Wrench load = bent_load() + Wrench(-0.05 * k, 0.02 * k, 0.0);
      const ForwardEquilibrium problem(m, u, load);
      const SolveReport a = warm->solve(problem, &x_warm);
      const SolveReport b = make_forward_backend("ipopt")->solve(problem, &x_cold);
      ASSERT_TRUE(a.converged()) << "n = " << segments << ", step " << k << ": " << a.message;
      ASSERT_TRUE(b.converged()) << "n = " << segments << ", step " << k << ": " << b.message;
      EXPECT_EQ(a.iterations, b.iterations) << "step " << k;
      EXPECT_LE(a.residual_inf, 1e-10);
      EXPECT_LT((pose_of(problem, x_warm) - pose_of(problem, x_cold)).lpNorm<Eigen::Infinity>(), kPoseAgreement)
          << "step " << k;
      // Keep the two chains on one start, so that each step compares like with like.
      x_cold = x_warm;
    }
  }
}

// The singular closure at home takes the second run (least-norm tip
// wrenches, constraint regularisation on): with the kept TNLP and options
// changed between the runs, the same answer as `ipopt`.
TEST(IpoptWarm, SharesAnAxialLoadAtHomeAsIpoptDoes) {
  const Model m = default_model();
  const Inputs home = (Inputs() << -0.04, 0.0, 0.0, 0.0, 0.04, 0.0).finished();
  const Wrench load(0.0, -3.0, 0.01);
  ForwardSolveOptions opt;
  opt.solver = "ipopt";
  const ForwardResult cold = solve_forward(m, home, load, opt);
  opt.solver = "ipopt-warm";
  const ForwardResult warm = solve_forward(m, home, load, opt);
  ASSERT_TRUE(cold.report.converged()) << cold.report.message;
  ASSERT_TRUE(warm.report.converged()) << warm.report.message;
  const ForwardEquilibrium problem(m, home, load);
  EXPECT_LT((pose_of(problem, warm.state) - pose_of(problem, cold.state)).lpNorm<Eigen::Infinity>(), 1e-9);
  // The least-norm wrenches to 1e-9 N, as SharesAnAxialLoadAtHomeByLeastNorm.
  EXPECT_LT((wrenches(problem, warm.state) - wrenches(problem, cold.state)).lpNorm<Eigen::Infinity>(), 1e-9);

  // One solve from the straight state, which ends in the second run: the
  // first solve of the kept backend (OptimizeTNLP) and the next ones
  // (ReOptimizeTNLP) answer as `ipopt`.
  const Eigen::VectorXd straight = problem.straight_state(Pose(0.0, 0.25, 0.0));
  Eigen::VectorXd x_cold = straight;
  const SolveReport rc = make_forward_backend("ipopt")->solve(problem, &x_cold);
  ASSERT_TRUE(rc.converged()) << rc.message;
  EXPECT_NE(rc.message.find("least-norm"), std::string::npos) << rc.message;
  const auto kept = make_forward_backend("ipopt-warm");
  for (int k = 0; k < 3; ++k) {
    Eigen::VectorXd x = straight;
    const SolveReport rw = kept->solve(problem, &x);
    ASSERT_TRUE(rw.converged()) << rw.message;
    EXPECT_NE(rw.message.find("least-norm"), std::string::npos) << rw.message;
    EXPECT_EQ(rw.iterations, rc.iterations);
    EXPECT_LT((x - x_cold).lpNorm<Eigen::Infinity>(), 1e-9);
  }
}

TEST(IpoptWarm, PrintsNothing) {
  const Model m = default_model();
  const ForwardEquilibrium problem(m, bent_inputs(), bent_load());
  const auto warm = make_forward_backend("ipopt-warm");
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  for (int k = 0; k < 2; ++k) {  // OptimizeTNLP, then ReOptimizeTNLP
    Eigen::VectorXd x = guess_state(problem, Pose(0.0, 0.22, 0.1));
    warm->solve(problem, &x);
  }
  const std::string out = ::testing::internal::GetCapturedStdout();
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "");
  EXPECT_EQ(err, "");
}

}  // namespace
}  // namespace ppcm
