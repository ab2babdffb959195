// The NLopt inverse backends (`nlopt`: SLSQP over all inverse unknowns;
// `nlopt-global`: multistart over the redundancy) on the default model
// (n = 20): the round trip of what they return, agreement of `nearest` with
// the Gauss-Newton `newton` backend, optimality along the solution set
// checked from outside the backend, the input limits as active bounds,
// attainable target stiffnesses found again, and failures reported as
// failures.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/problems/inverse_objectives.hpp"
#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/inverse_backend.hpp"
#include "ppcm/solvers/inverse_solve.hpp"

namespace ppcm {
namespace {

const std::vector<Pose> kPoses = {Pose(0.01, 0.24, 0.05), Pose(-0.02, 0.235, -0.1), Pose(0.03, 0.22, 0.2)};

double residual_inf(const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  Eigen::VectorXd r;
  ForwardData data = problem.make_data();
  EXPECT_TRUE(problem.evaluate(y, &r, nullptr, data));
  return r.lpNorm<Eigen::Infinity>();
}

double value_of(const InverseObjective& objective, const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  double f = 0.0;
  EXPECT_TRUE(objective.evaluate(problem, y, &f, nullptr));
  return f;
}

// The feasible point solve_inverse starts its backend from: pose tracking
// from the straight configuration (Gauss-Newton, stopped when feasible).
Eigen::VectorXd tracked_start(const Model& m, const Pose& pose, const Wrench& load) {
  InverseSolveOptions o;
  o.solver = "newton";
  o.backend.stop_when_feasible = true;
  const InverseResult r =
      solve_inverse(m, pose, load, NearestObjective(straight_configuration(m).inputs, characteristic_length(m)), o);
  EXPECT_TRUE(r.report.converged()) << r.report.message;
  return r.y;
}

// The inputs of y, solved forward with `newton` from the state in y, reach
// the pose: the forward residual's tolerance 1e-10 times |J^-1| ~ 1e2 leaves
// 1e-8 in the pose.
void expect_round_trip(const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  ForwardEquilibrium forward = problem.forward_at(problem.inputs_of(y));
  Eigen::VectorXd x = problem.forward_state_of(y);
  const SolveReport rep = make_forward_backend("newton")->solve(forward, &x);
  ASSERT_TRUE(rep.converged()) << rep.message;
  EXPECT_LT((x.tail<3>() - problem.pose()).lpNorm<Eigen::Infinity>(), 1e-8);
}

// Optimality seen from outside the backend: feasible neighbours of y on the
// solution set (the `newton` backend walking from y towards inputs moved by
// 1e-3 rad or 1e-3 l in each input, both signs) have no lower objective.
// Over such a step the objective grows by ~lambda/2 (1e-3)^2 >= ~1e-9 (the
// reduced curvature lambda is 1e-2..1 here), the restoration's round-off
// moves it by ~1e-14: a decrease beyond 1e-12 would be a direction of
// descent the backend missed.
void expect_no_feasible_descent(const InverseEquilibrium& problem, const InverseObjective& objective,
                                const Eigen::VectorXd& y) {
  const double f = value_of(objective, problem, y);
  const double l = characteristic_length(problem.model());
  InverseBackendOptions walk;
  walk.max_iterations = 50;
  auto newton = make_inverse_backend("newton", walk);
  Eigen::VectorXd lower, upper;
  problem.bounds(&lower, &upper);
  int compared = 0;
  for (int i = 0; i < 6; ++i) {
    for (double sign : {-1.0, 1.0}) {
      Inputs target = y.head<6>();
      target(i) += sign * 1e-3 * (i % 2 == 0 ? l : 1.0);
      Eigen::VectorXd neighbour = y;
      newton->solve(problem, NearestObjective(target, l), &neighbour);
      if (!(residual_inf(problem, neighbour) <= 1e-9)) continue;
      if ((neighbour.head<6>().array() < lower.head<6>().array()).any() ||
          (neighbour.head<6>().array() > upper.head<6>().array()).any())
        continue;  // outside the limits: not a competitor
      EXPECT_GE(value_of(objective, problem, neighbour), f - 1e-12)
          << objective.name() << ": input " << i << (sign > 0 ? " +" : " -");
      ++compared;
    }
  }
  // Some neighbours must have been feasible competitors, or nothing was shown.
  EXPECT_GT(compared, 0) << objective.name() << ": every neighbour was skipped";
}

// The relative error of K against the target in every direction: the
// largest |eigenvalue - 1| of K_t^-1/2 K K_t^-1/2 (K symmetrised). A norm
// bound |K - K_t| <= 1 % |K| would only see the stiffest directions, which
// dominate |K|.
double relative_stiffness_error(const Eigen::Matrix3d& K, const Eigen::Matrix3d& target) {
  const Eigen::Matrix3d T = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(target).operatorInverseSqrt();
  const Eigen::Matrix3d M = T * (0.5 * (K + K.transpose())) * T;
  return (Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(M).eigenvalues().array() - 1).abs().maxCoeff();
}

TEST(NloptInverse, NearestAgreesWithNewtonAndRoundTrips) {
  const Model m = default_model();
  const NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  for (const Pose& pose : kPoses) {
    SCOPED_TRACE(testing::Message() << "pose " << pose.transpose());
    InverseSolveOptions o;
    o.solver = "nlopt";
    const InverseResult r = solve_inverse(m, pose, Wrench::Zero(), nearest, o);
    ASSERT_TRUE(r.report.converged()) << r.report.message;
    o.solver = "newton";
    const InverseResult reference = solve_inverse(m, pose, Wrench::Zero(), nearest, o);
    ASSERT_TRUE(reference.report.converged()) << reference.report.message;
    // Both from the same tracked point to a KKT point of the same local
    // minimum, where f - f* ~ lambda/2 |du|_W^2 with a reduced curvature
    // lambda ~ 1 in this metric: newton stops at tangent steps of at most
    // 2e-7 in the W metric (measured at these poses),
    // SLSQP at a projected gradient <= 1e-5 |g| with |g| <= 0.6, so f
    // agrees to ~2e-11 and the inputs to ~6e-6 (measured: 4e-15, 7e-11).
    EXPECT_NEAR(r.objective_value.value(), reference.objective_value.value(), 1e-10);
    EXPECT_LT((r.inputs - reference.inputs).cwiseProduct(nearest.weights().cwiseSqrt()).lpNorm<Eigen::Infinity>(),
              1e-5);
    const InverseEquilibrium problem(m, pose, Wrench::Zero());
    EXPECT_LE(residual_inf(problem, r.y), 1e-9);
    expect_round_trip(problem, r.y);
    EXPECT_NO_THROW(check_inputs(m, r.inputs));
  }
}

TEST(NloptInverse, MinEnergyLowersTheEnergyOfTheFeasibleStartAndIsLocallyOptimal) {
  const Model m = default_model();
  const auto energy = make_min_energy_objective();
  auto backend = make_inverse_backend("nlopt");
  for (const Pose& pose : kPoses) {
    SCOPED_TRACE(testing::Message() << "pose " << pose.transpose());
    const InverseEquilibrium problem(m, pose, Wrench::Zero());
    const Eigen::VectorXd start = tracked_start(m, pose, Wrench::Zero());
    ASSERT_LE(residual_inf(problem, start), 1e-9);
    Eigen::VectorXd y = start;
    const SolveReport rep = backend->solve(problem, *energy, &y);
    ASSERT_TRUE(rep.converged()) << rep.message;
    EXPECT_EQ(rep.solver, "nlopt");
    EXPECT_GT(rep.iterations, 0);
    EXPECT_EQ(rep.history.size(), static_cast<size_t>(rep.iterations));
    EXPECT_LE(residual_inf(problem, y), 1e-9);
    EXPECT_LE(rep.residual_inf, 1e-9);
    EXPECT_LT(value_of(*energy, problem, y), value_of(*energy, problem, start));
    expect_round_trip(problem, y);
    expect_no_feasible_descent(problem, *energy, y);
    // The same through solve_inverse (its checks: limits, round trip, stability).
    InverseSolveOptions o;
    o.solver = "nlopt";
    const InverseResult r = solve_inverse(m, pose, Wrench::Zero(), *energy, o);
    ASSERT_TRUE(r.report.converged()) << r.report.message;
    EXPECT_NEAR(r.objective_value.value(), value_of(*energy, problem, y), 1e-12);
  }
}

TEST(NloptInverse, NearestUnderALoadAgreesWithNewtonAndIsLocallyOptimal) {
  // Under a load the two backends can end in different local minima (at
  // load (0.1, -0.2, 0) and pose (0.01, 0.24, 0.05): nlopt 0.0756, newton
  // 0.0836; SLSQP leaves the solution set on its way, the feasible-path
  // newton does not). Here they share one, to the same precision as above.
  const Model m = default_model();
  const Wrench load(-0.2, -0.5, 0.0);
  const Pose pose(-0.02, 0.235, -0.1);
  const NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  const InverseEquilibrium problem(m, pose, load);
  const Eigen::VectorXd start = tracked_start(m, pose, load);
  Eigen::VectorXd y = start, reference = start;
  const SolveReport rep = make_inverse_backend("nlopt")->solve(problem, nearest, &y);
  ASSERT_TRUE(rep.converged()) << rep.message;
  ASSERT_TRUE(make_inverse_backend("newton")->solve(problem, nearest, &reference).converged());
  const double f_reference = value_of(nearest, problem, reference);  // 0.0978
  EXPECT_NEAR(value_of(nearest, problem, y), f_reference, 1e-10);
  expect_round_trip(problem, y);
  expect_no_feasible_descent(problem, nearest, y);
}

TEST(NloptInverse, InputLimitsAreActiveBounds) {
  // Revolute limits of +-0.03 rad exclude the unconstrained `nearest`
  // optimum at this pose (its |psi| reaches 0.05): SLSQP must end on the
  // limit, converged by the bound-aware optimality test, and cost more than
  // the unconstrained optimum.
  Model m = default_model();
  const Pose pose(0.03, 0.22, 0.2);
  const NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  InverseSolveOptions o;
  o.solver = "newton";
  const InverseResult unbounded = solve_inverse(m, pose, Wrench::Zero(), nearest, o);
  ASSERT_TRUE(unbounded.report.converged()) << unbounded.report.message;
  const double psi_max = std::max({std::abs(unbounded.inputs(1)), std::abs(unbounded.inputs(3)), std::abs(unbounded.inputs(5))});
  ASSERT_GT(psi_max, 0.045);

  m.revolute_limits = {-0.03, 0.03};
  const InverseEquilibrium problem(m, pose, Wrench::Zero());
  Eigen::VectorXd y = problem.pack(unbounded.inputs, problem.forward_state_of(unbounded.y));  // outside the new limits
  const SolveReport rep = make_inverse_backend("nlopt")->solve(problem, nearest, &y);
  ASSERT_TRUE(rep.converged()) << rep.message;
  EXPECT_NE(rep.message.find("at a limit"), std::string::npos) << rep.message;
  EXPECT_NO_THROW(check_inputs(m, y.head<6>()));
  int at_limit = 0;
  for (int j = 0; j < 3; ++j) at_limit += std::abs(std::abs(y(2 * j + 1)) - 0.03) < 1e-12;
  EXPECT_GE(at_limit, 1);
  EXPECT_LE(residual_inf(problem, y), 1e-9);
  EXPECT_GT(value_of(nearest, problem, y), unbounded.objective_value.value());
  expect_round_trip(problem, y);
  expect_no_feasible_descent(problem, nearest, y);
}

TEST(NloptInverse, GlobalIsNoWorseThanLocalFromTheSameStart) {
  const Model m = default_model();
  const Pose pose = kPoses[0];
  const InverseEquilibrium problem(m, pose, Wrench::Zero());
  const Eigen::VectorXd start = tracked_start(m, pose, Wrench::Zero());
  const auto energy = make_min_energy_objective();
  const NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  for (const InverseObjective* objective : std::vector<const InverseObjective*>{energy.get(), &nearest}) {
    SCOPED_TRACE(objective->name());
    Eigen::VectorXd local = start, global = start;
    const SolveReport local_rep = make_inverse_backend("nlopt")->solve(problem, *objective, &local);
    const SolveReport global_rep = make_inverse_backend("nlopt-global")->solve(problem, *objective, &global);
    ASSERT_TRUE(local_rep.converged()) << local_rep.message;
    ASSERT_TRUE(global_rep.converged()) << global_rep.message;
    EXPECT_EQ(global_rep.solver, "nlopt-global");
    // Its first local run is exactly `nlopt` from this start; rounding only.
    EXPECT_LE(value_of(*objective, problem, global), value_of(*objective, problem, local) + 1e-14);
    EXPECT_LE(residual_inf(problem, global), 1e-9);
    expect_round_trip(problem, global);
  }
}

TEST(NloptInverse, AnAttainableTargetStiffnessIsFoundAgain) {
  // K of a known stable equilibrium (inputs u, loaded) as the target at its
  // pose: the global search from a cold start must reach it. The
  // inputs may differ from u (another equilibrium with the same K would do);
  // the achieved K must be within 1 % of it in every direction.
  const Model m = default_model();
  const Wrench load(0.3, -0.5, 0.01);
  for (const Inputs& u : {(Inputs() << -0.05, 0.1, 0.01, -0.05, 0.06, 0.08).finished(),
                          (Inputs() << -0.03, -0.2, 0.0, 0.1, 0.05, 0.3).finished()}) {
    SCOPED_TRACE(testing::Message() << "u " << u.transpose());
    const ForwardResult f = solve_forward(m, u, load, {});
    ASSERT_TRUE(f.report.converged()) << f.report.message;
    ASSERT_TRUE(f.analysis.stiffness.has_value());
    const Eigen::Matrix3d K = *f.analysis.stiffness;
    const auto target = make_target_stiffness_objective(K);
    InverseSolveOptions o;
    o.solver = "nlopt-global";
    const InverseResult r = solve_inverse(m, f.state.tail<3>(), load, *target, o);
    ASSERT_TRUE(r.report.converged()) << r.report.message;
    EXPECT_LT(r.objective_value.value(), 1e-8);  // measured 1e-24: the target itself
    ASSERT_TRUE(r.equilibrium.analysis.stiffness.has_value());
    // Within 1 % in every direction (the README's claim).
    EXPECT_LT(relative_stiffness_error(*r.equilibrium.analysis.stiffness, K), 0.01);
    EXPECT_LT(r.pose_error.lpNorm<Eigen::Infinity>(), 1e-8);
  }
}

TEST(NloptInverse, TargetStiffnessFromNearbyInputsConvergesLocally) {
  // From inputs near the equilibrium that has the target K, `nlopt` alone
  // reaches f ~ 0: the stationarity test passes where f attains 0 and its
  // gradient vanishes with it.
  const Model m = default_model();
  const Wrench load(0.3, -0.5, 0.01);
  const Inputs u = (Inputs() << -0.05, 0.1, 0.01, -0.05, 0.06, 0.08).finished();
  const ForwardResult f = solve_forward(m, u, load, {});
  ASSERT_TRUE(f.report.converged());
  const auto target = make_target_stiffness_objective(*f.analysis.stiffness);
  InverseSolveOptions o;
  o.solver = "nlopt";
  o.start_inputs = u + (Inputs() << 0.002, -0.03, 0.001, 0.02, -0.002, 0.03).finished();
  const InverseResult r = solve_inverse(m, f.state.tail<3>(), load, *target, o);
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  EXPECT_LT(r.objective_value.value(), 1e-8);
  ASSERT_TRUE(r.equilibrium.analysis.stiffness.has_value());
  EXPECT_LT(relative_stiffness_error(*r.equilibrium.analysis.stiffness, *f.analysis.stiffness), 0.01);
}

TEST(NloptInverse, AnExhaustedBudgetIsReportedWithTheBestFeasiblePoint) {
  const Model m = default_model();
  const Pose pose = kPoses[1];
  const InverseEquilibrium problem(m, pose, Wrench::Zero());
  const Eigen::VectorXd start = tracked_start(m, pose, Wrench::Zero());
  const auto energy = make_min_energy_objective();
  InverseBackendOptions tight;
  tight.max_iterations = 2;
  for (const char* name : {"nlopt", "nlopt-global"}) {
    SCOPED_TRACE(name);
    Eigen::VectorXd y = start;
    const SolveReport rep = make_inverse_backend(name, tight)->solve(problem, *energy, &y);
    EXPECT_FALSE(rep.converged());
    EXPECT_FALSE(rep.message.empty());
    // Still a feasible point, no worse than the start.
    EXPECT_LE(residual_inf(problem, y), 1e-9);
    EXPECT_LE(value_of(*energy, problem, y), value_of(*energy, problem, start));
  }
  Eigen::VectorXd y = start;
  const SolveReport rep = make_inverse_backend("nlopt", tight)->solve(problem, *energy, &y);
  EXPECT_EQ(rep.status, SolveStatus::kIterationLimit);
  EXPECT_NE(rep.message.find("MAXEVAL_REACHED"), std::string::npos) << rep.message;
  EXPECT_LE(rep.iterations, 2);
  // Through solve_inverse: a failure, with the point.
  InverseSolveOptions o;
  o.solver = "nlopt";
  o.backend.max_iterations = 2;
  const InverseResult r = solve_inverse(m, pose, Wrench::Zero(), *energy, o);
  EXPECT_FALSE(r.report.converged());
  EXPECT_TRUE(r.has_point);
  EXPECT_NE(r.report.message.find("nlopt"), std::string::npos) << r.report.message;
}

TEST(NloptInverse, StopWhenFeasibleRestoresTheEquilibrium) {
  // From the straight state at the asked pose (not an equilibrium there),
  // the first feasible point ends the run.
  const Model m = default_model();
  const Pose pose = kPoses[0];
  const InverseEquilibrium problem(m, pose, Wrench::Zero());
  const Eigen::VectorXd start = tracked_start(m, pose, Wrench::Zero());
  Eigen::VectorXd y = start;
  y.head<6>() += (Inputs() << 0.002, 0.01, -0.001, 0.01, 0.002, -0.01).finished();
  ASSERT_GT(residual_inf(problem, y), 1e-6);
  InverseBackendOptions o;
  o.stop_when_feasible = true;
  const NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  const SolveReport rep = make_inverse_backend("nlopt", o)->solve(problem, nearest, &y);
  ASSERT_TRUE(rep.converged()) << rep.message;
  EXPECT_LE(residual_inf(problem, y), 1e-9);
}

TEST(NloptInverse, InvalidOptionsAndStartsAreRefused) {
  const Model m = default_model();
  const InverseEquilibrium problem(m, kPoses[0], Wrench::Zero());
  const NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  const Eigen::VectorXd good = tracked_start(m, kPoses[0], Wrench::Zero());
  InverseBackendOptions bad;
  bad.max_iterations = 0;
  Eigen::VectorXd y = good;
  EXPECT_EQ(make_inverse_backend("nlopt", bad)->solve(problem, nearest, &y).status, SolveStatus::kInvalidOptions);
  bad = {};
  bad.constraint_tolerance = 0;
  EXPECT_EQ(make_inverse_backend("nlopt", bad)->solve(problem, nearest, &y).status, SolveStatus::kInvalidOptions);
  Eigen::VectorXd short_y = good.head(10);
  EXPECT_EQ(make_inverse_backend("nlopt")->solve(problem, nearest, &short_y).status, SolveStatus::kInvalidOptions);
  y = good;
  y(8) = std::nan("");
  EXPECT_EQ(make_inverse_backend("nlopt")->solve(problem, nearest, &y).status, SolveStatus::kNumericalFailure);
  // A stiffness objective where the compliance is not defined: the
  // straight strips at home (M singular) cannot start.
  const Pose home = straight_configuration(m).pose;
  const InverseEquilibrium at_home(m, home, Wrench::Zero());
  Eigen::VectorXd straight = at_home.pack(straight_configuration(m).inputs, at_home.forward().straight_state(home));
  const auto target = make_target_stiffness_objective(Eigen::Matrix3d::Identity() * 100.0);
  const SolveReport rep = make_inverse_backend("nlopt")->solve(at_home, *target, &straight);
  EXPECT_EQ(rep.status, SolveStatus::kNumericalFailure);
  EXPECT_NE(rep.message.find("cannot be evaluated"), std::string::npos) << rep.message;
}

}  // namespace
}  // namespace ppcm
