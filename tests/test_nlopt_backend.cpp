// The NLopt backends (energy form, multipliers recovered from stationarity)
// against newton-dense: same pose and tip wrenches from a perturbed
// equilibrium and from a guessed arc, with and without axial compliance;
// the recovered multipliers at an exact equilibrium; the rank-deficient home
// configuration; failures reported as failures.
#include <cmath>
#include <string>
#include <tuple>

#include <gtest/gtest.h>

#include <Eigen/LU>

#include "ppcm/solvers/registry.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/state_conversion.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm {
namespace {

const std::string kBackends[] = {"nlopt", "nlopt-auglag"};

Model model_with(bool axial) {
  Model m = default_model();
  m.discretization.axial_compliance = axial;
  return m;
}

// The loaded, bent configuration: all three strips bend, the platform turns.
Inputs bent_inputs() {
  Inputs u;
  u << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2;
  return u;
}
const Wrench kLoad(1.0, -2.0, 0.05);

Eigen::VectorXd reference_equilibrium(const Model& m, const Inputs& u, const Wrench& load) {
  ForwardSolveOptions o;
  o.solver = "newton-dense";
  const ForwardResult ref = solve_forward(m, u, load, o);
  EXPECT_TRUE(ref.report.converged()) << ref.report.message;
  return ref.state;
}

// First-order bound on |x - x_ref| per unknown from the forward residual r at
// x: x - x_ref ~ J^-1 r, so |dx_i| <= sum_k |J^-1_ik| |r|_inf. Doubled for
// the second-order terms.
Eigen::VectorXd error_bound(const ForwardEquilibrium& p, const Eigen::VectorXd& x_ref, double residual_inf) {
  ForwardData data = p.make_data();
  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  p.evaluate(x_ref, &r, &J, data);
  const Eigen::MatrixXd J_inv = J.fullPivLu().inverse();
  return 2.0 * residual_inf * J_inv.cwiseAbs().rowwise().sum();
}

enum class Start { kPerturbed, kGuessedArc };

class NloptReaches : public ::testing::TestWithParam<std::tuple<std::string, bool, Start>> {};

TEST_P(NloptReaches, ThePoseAndWrenchesOfNewtonDense) {
  const auto& [name, axial, start] = GetParam();
  const Model m = model_with(axial);
  const ForwardEquilibrium p(m, bent_inputs(), kLoad);
  const Eigen::VectorXd x_ref = reference_equilibrium(m, bent_inputs(), kLoad);
  const ForwardLayout& L = p.layout();
  const Pose pose_ref = x_ref.segment<3>(L.pose());

  Eigen::VectorXd x;
  if (start == Start::kPerturbed) {
    // 1 % of a joint's value plus 1e-3 on every joint (axial joints: 1e-9 m,
    // their equilibrium extension is ~1e-8 m), 5 mm / 0.01 rad on the pose.
    x = x_ref;
    for (int i = 0; i < 3 * L.np; ++i) {
      const bool axial_joint = axial && i % 2 == 1;
      x(i) += (0.01 * std::abs(x(i)) + (axial_joint ? 1e-9 : 1e-3)) * std::sin(0.7 * i + 0.3);
    }
    x.segment<3>(L.pose()) += Pose(0.005, -0.002, 0.01);
  } else {
    x = guess_state(p, pose_ref + Pose(0.005, 0.005, 0.05));
  }

  const SolveReport rep = make_forward_backend(name)->solve(p, &x);
  ASSERT_TRUE(rep.converged()) << rep.message;
  EXPECT_EQ(rep.solver, name);
  EXPECT_LE(rep.residual_inf, forward_backend("nlopt").defaults.residual_tolerance);

  // The answer is an equilibrium by the forward residual, recomputed here.
  ForwardData data = p.make_data();
  Eigen::VectorXd r;
  ASSERT_TRUE(p.evaluate(x, &r, nullptr, data));
  EXPECT_NEAR(r.lpNorm<Eigen::Infinity>(), rep.residual_inf, 1e-15);

  // Every unknown (joints, spatial wrenches, pose) agrees with newton-dense
  // within what the residual leaves undetermined (see error_bound).
  const Eigen::VectorXd bound = error_bound(p, x_ref, rep.residual_inf);
  for (int i = 0; i < L.size(); ++i)
    EXPECT_LE(std::abs(x(i) - x_ref(i)), bound(i) + 1e-12) << "unknown " << i;
  // And absolutely, as test_backends asks of every backend: 1e-6 m/rad,
  // 1e-5 N. (|J^-1| row sums are 28 on the pose and 1.7e3 on the wrenches
  // here, so at |r| = 1e-8 the bound is 6e-7 and 3e-5; measured errors are
  // below 5e-9 and 2.4e-6.)
  EXPECT_LT((x.segment<3>(L.pose()) - pose_ref).lpNorm<Eigen::Infinity>(), 1e-6);
  EXPECT_LT((x.segment<9>(L.wrench(0)) - x_ref.segment<9>(L.wrench(0))).lpNorm<Eigen::Infinity>(), 1e-5);

  // One history record per objective evaluation; the answer is the best one.
  ASSERT_EQ(static_cast<int>(rep.history.size()), rep.iterations);
  double best = HUGE_VAL;
  for (const IterationRecord& h : rep.history) best = std::min(best, h.residual_inf);
  EXPECT_EQ(best, rep.residual_inf);
}

std::string reaches_name(const ::testing::TestParamInfo<NloptReaches::ParamType>& info) {
  std::string n = std::get<0>(info.param) + (std::get<1>(info.param) ? "_axial" : "_inextensible") +
                  (std::get<2>(info.param) == Start::kPerturbed ? "_from_perturbed" : "_from_guessed_arc");
  for (char& ch : n)
    if (ch == '-') ch = '_';
  return n;
}

INSTANTIATE_TEST_SUITE_P(Nlopt, NloptReaches,
                         ::testing::Combine(::testing::ValuesIn(kBackends), ::testing::Bool(),
                                            ::testing::Values(Start::kPerturbed, Start::kGuessedArc)),
                         reaches_name);

class NloptBackend : public ::testing::TestWithParam<std::string> {};

TEST_P(NloptBackend, RecoversTheTipWrenchesOfNewtonDenseAtItsEquilibrium) {
  for (const bool axial : {false, true}) {
    const Model m = model_with(axial);
    const ForwardEquilibrium p(m, bent_inputs(), kLoad);
    const Eigen::VectorXd x_ref = reference_equilibrium(m, bent_inputs(), kLoad);
    // Start at newton-dense's equilibrium with its wrenches zeroed: the energy
    // form never reads them, so the first evaluation must recover them.
    Eigen::VectorXd x = forward_state(p, energy_variables(p, x_ref), Multipliers::Zero());
    const SolveReport rep = make_forward_backend(GetParam())->solve(p, &x);
    ASSERT_TRUE(rep.converged()) << rep.message;
    EXPECT_EQ(rep.iterations, 1) << "the start is already an equilibrium";
    // newton-dense's state satisfies the equations to ~5e-13; the
    // least-squares solve amplifies that by 1/sigma_min(A) (56 here, 2 with
    // axial compliance). Measured: 2e-12.
    const Multipliers lambda = tip_multipliers(p, x), lambda_ref = tip_multipliers(p, x_ref);
    EXPECT_LT((lambda - lambda_ref).lpNorm<Eigen::Infinity>(), 1e-9) << "axial " << axial << "\n"
                                                                     << lambda.transpose() << "\n"
                                                                     << lambda_ref.transpose();
    EXPECT_FALSE(rep.history.front().minimum_norm);
  }
}

TEST_P(NloptBackend, GivesTheMinimumNormWrenchesAtTheRankDeficientHome) {
  // Straight parallel strips under a vertical load (docs/model.md §14): any
  // self-balanced set of axial forces can be added, A is rank-deficient.
  // Platform equilibrium and the moment balance fix f1 = f3, f1 + f2 + f3 =
  // fy; the minimum-norm member shares the load equally: fy / 3 per strip.
  const Model m = default_model();
  const StraightConfiguration home = straight_configuration(m);
  const Wrench load(0.0, -1.5, 0.0);  // well below the buckling load (~3.4 N per strip)
  const ForwardEquilibrium p(m, home.inputs, load);
  Eigen::VectorXd x = p.straight_state(home.pose);
  const SolveReport rep = make_forward_backend(GetParam())->solve(p, &x);
  ASSERT_TRUE(rep.converged()) << rep.message;
  EXPECT_TRUE(rep.history.front().minimum_norm);
  EXPECT_NE(rep.message.find("not unique"), std::string::npos) << rep.message;
  const Multipliers lambda = tip_multipliers(p, x);
  for (int j = 0; j < kNumLimbs; ++j)
    EXPECT_LT((lambda.segment<3>(3 * j) - Eigen::Vector3d(0, load(1) / 3, 0)).lpNorm<Eigen::Infinity>(), 1e-12)
        << "limb " << j << ": " << lambda.segment<3>(3 * j).transpose();
}

TEST_P(NloptBackend, ReportsAnIterationLimitAsFailureWithAMessage) {
  const Model m = default_model();
  const ForwardEquilibrium p(m, bent_inputs(), kLoad);
  ForwardBackendOptions o;
  o.max_iterations = 3;  // objective evaluations, for both NLopt backends
  // A straight state at a far pose: three evaluations cannot get there.
  Eigen::VectorXd x = p.straight_state(Pose(0.05, 0.2, 0.3));
  const Eigen::VectorXd x0 = x;
  const SolveReport rep = make_forward_backend(GetParam(), o)->solve(p, &x);
  EXPECT_EQ(rep.status, SolveStatus::kIterationLimit) << rep.message;
  EXPECT_FALSE(rep.converged());
  EXPECT_EQ(rep.iterations, 3);
  EXPECT_NE(rep.message.find("MAXEVAL_REACHED"), std::string::npos) << rep.message;
  EXPECT_GT(rep.residual_inf, forward_backend("nlopt").defaults.residual_tolerance);
  EXPECT_EQ(x, x0) << "a failed solve leaves the start";
}

TEST_P(NloptBackend, HonoursAnExplicitTolerance) {
  const Model m = default_model();
  const ForwardEquilibrium p(m, bent_inputs(), kLoad);
  const Eigen::VectorXd x_ref = reference_equilibrium(m, bent_inputs(), kLoad);
  const Pose start_pose = x_ref.segment<3>(p.layout().pose()) + Pose(0.005, 0.005, 0.05);
  int evaluations_at_default = 0;
  for (const double tol : {0.0, 1e-5}) {  // 0: the backend's own default (the registry's, 1e-8)
    ForwardBackendOptions o = forward_backend(GetParam()).defaults;
    if (tol > 0) o.residual_tolerance = tol;
    Eigen::VectorXd x = guess_state(p, start_pose);
    const SolveReport rep = make_forward_backend(GetParam(), o)->solve(p, &x);
    ASSERT_TRUE(rep.converged()) << rep.message;
    if (tol == 0) {
      EXPECT_LE(rep.residual_inf, forward_backend(GetParam()).defaults.residual_tolerance);
      evaluations_at_default = rep.iterations;
    } else {
      EXPECT_LE(rep.residual_inf, tol);
      EXPECT_LT(rep.iterations, evaluations_at_default) << "a looser criterion stops earlier";
    }
  }
}

TEST_P(NloptBackend, ReportsATolerancePastItsReachAsFailureNamingNloptsCode) {
  // 1e-15 is below the rounding floor of the energy form's optimum (SLSQP
  // reaches 1.6e-14, AUGLAG 4e-12 here): NLopt's fallback tests end the run.
  const ForwardEquilibrium p(default_model(), bent_inputs(), kLoad);
  const Eigen::VectorXd x_ref = reference_equilibrium(default_model(), bent_inputs(), kLoad);
  ForwardBackendOptions o = forward_backend(GetParam()).defaults;
  o.residual_tolerance = 1e-15;
  Eigen::VectorXd x = guess_state(p, x_ref.segment<3>(p.layout().pose()) + Pose(0.005, 0.005, 0.05));
  const SolveReport rep = make_forward_backend(GetParam(), o)->solve(p, &x);
  EXPECT_FALSE(rep.converged());
  EXPECT_TRUE(rep.status == SolveStatus::kNoProgress || rep.status == SolveStatus::kNumericalFailure)
      << to_string(rep.status);
  EXPECT_NE(rep.message.find("ended with"), std::string::npos) << rep.message;
  EXPECT_GT(rep.residual_inf, 1e-15);
}

TEST_P(NloptBackend, ContinuesFromTheStraightConfigurationToNewtonDensesEquilibrium) {
  // solve_forward starts at the straight, rank-deficient home configuration
  // and calls the backend at every continuation step.
  ForwardSolveOptions o;
  o.solver = GetParam();
  const ForwardResult r = solve_forward(default_model(), bent_inputs(), kLoad, o);
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  EXPECT_TRUE(r.analysis.stable);
  const Eigen::VectorXd x_ref = reference_equilibrium(default_model(), bent_inputs(), kLoad);
  const ForwardEquilibrium p(default_model(), bent_inputs(), kLoad);
  const ForwardLayout& L = p.layout();
  // As in ThePoseAndWrenchesOfNewtonDense: 1e-6 m/rad, 1e-5 N.
  EXPECT_LT((r.state.segment<3>(L.pose()) - x_ref.segment<3>(L.pose())).lpNorm<Eigen::Infinity>(), 1e-6);
  EXPECT_LT((r.state.segment<9>(L.wrench(0)) - x_ref.segment<9>(L.wrench(0))).lpNorm<Eigen::Infinity>(), 1e-5);
}

TEST_P(NloptBackend, RefusesInvalidOptions) {
  const ForwardEquilibrium p(default_model(), bent_inputs(), kLoad);
  for (const auto& [iterations, tol] : {std::pair{0, 1e-8}, std::pair{10, -1.0}}) {
    ForwardBackendOptions o;
    o.max_iterations = iterations;
    o.residual_tolerance = tol;
    Eigen::VectorXd x = p.straight_state(Pose(0, 0.25, 0));
    const SolveReport rep = make_forward_backend(GetParam(), o)->solve(p, &x);
    EXPECT_EQ(rep.status, SolveStatus::kInvalidOptions);
    EXPECT_FALSE(rep.message.empty());
  }
}

TEST_P(NloptBackend, ReportsANonFiniteStartAsNumericalFailure) {
  const ForwardEquilibrium p(default_model(), bent_inputs(), kLoad);
  Eigen::VectorXd x = p.straight_state(Pose(0, 0.25, 0));
  x(0) = NAN;
  const SolveReport rep = make_forward_backend(GetParam())->solve(p, &x);
  EXPECT_EQ(rep.status, SolveStatus::kNumericalFailure);
  EXPECT_FALSE(rep.message.empty());
}

INSTANTIATE_TEST_SUITE_P(Nlopt, NloptBackend, ::testing::ValuesIn(kBackends),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param == "nlopt" ? std::string("slsqp") : std::string("auglag");
                         });

}  // namespace
}  // namespace ppcm
