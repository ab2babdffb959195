// The redundant inverse problem end to end: the inputs found, solved
// forward, give the asked pose; failures are reported as failures.
#include <algorithm>
#include <cmath>
#include <iostream>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <gtest/gtest.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/modes.hpp"

namespace ppcm {
namespace {

// The inputs found, solved forward independently of the inverse state, must
// hold a stable equilibrium at the asked pose, to 1e-8 (the forward
// residual's 1e-10 times |J^-1| ~ 1e2). First from the asked pose only (as
// --guess-pose: the strips clamped there in each of 8 bows, then the
// platform released); where that lands on another working mode of the same
// inputs, among every equilibrium find_modes finds at them (seeded with the
// asked pose too). Wrong inputs would hold the platform elsewhere.
void expect_forward_reaches(const Model& m, const InverseResult& r, const Pose& asked, const Wrench& load) {
  auto at_asked = [&](const ForwardResult& f) {
    return f.report.converged() && f.analysis.stable && (f.state.tail<3>() - asked).lpNorm<Eigen::Infinity>() < 1e-8;
  };
  ForwardSolveOptions o;
  o.guess_pose = asked;
  const ForwardResult f = solve_forward(m, r.inputs, load, o);
  if (at_asked(f)) return;
  ModesOptions search;
  search.guess_poses = {asked};
  const ModesResult modes = find_modes(m, r.inputs, load, search);
  const bool found = std::any_of(modes.modes.begin(), modes.modes.end(), at_asked);
  std::cout << "[inverse] at " << asked.transpose() << " --guess-pose reached another equilibrium; the asked pose "
            << (found ? "is" : "is not") << " among the " << modes.modes.size() << " equilibria found\n";
  const Pose reached = f.has_equilibrium() ? Pose(f.state.tail<3>()) : Pose::Constant(NAN);
  EXPECT_TRUE(found) << "asked " << asked.transpose() << "; --guess-pose reached " << reached.transpose() << "; "
                     << modes.message;
}

const std::vector<Pose> kPoses = {
    Pose(0.005, 0.245, 0.02), Pose(0.01, 0.24, 0.05), Pose(-0.02, 0.235, -0.1), Pose(0.03, 0.22, 0.2),
    Pose(0.0, 0.2, 0.0),
};

TEST(Inverse, NearestRoundTripsAcrossTheWorkspace) {
  const Model m = default_model();
  const Inputs home = straight_configuration(m).inputs;
  NearestObjective nearest(home, characteristic_length(m));
  int checked = 0;
  for (const std::string solver : {"newton", "ipopt"})
  for (const Pose& p : kPoses) {
    if (!has_inverse_backend(solver)) GTEST_SKIP() << "ipopt was not built (PPCM_WITH_IPOPT=OFF): newton's half only";
    InverseSolveOptions o;
    o.solver = solver;
    const InverseResult r = solve_inverse(m, p, Wrench::Zero(), nearest, o);
    ASSERT_TRUE(r.report.converged()) << solver << " at " << p.transpose() << ": " << r.report.message;
    // Not from continuation: that may land on another working mode of the
    // same inputs, and then proves nothing either way.
    expect_forward_reaches(m, r, p, Wrench::Zero());
    EXPECT_NO_THROW(check_inputs(m, r.inputs));
    ++checked;
  }
  EXPECT_EQ(checked, 2 * static_cast<int>(kPoses.size()));
}

// Lowered and symmetric poses: the strips must bow, and the straight start
// is singular (docs/model.md §14). Every objective's answer must be stable and
// round-trip (expect_forward_reaches).
TEST(Inverse, LoweredAndSymmetricPosesGetStableAnswersThatRoundTrip) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Model m = default_model();
  int checked = 0;
  for (const Pose& p : {Pose(0.0, 0.245, 0.0), Pose(0.0, 0.24, 0.0), Pose(0.01, 0.235, 0.0), Pose(0.0, 0.23, 0.0)})
    for (const std::string objective : {"nearest", "min-energy"}) {
      SCOPED_TRACE(::testing::Message() << objective << " at " << p.transpose());
      const auto f = make_objective(objective, m, {straight_configuration(m).inputs, {}, 0.01, {}});
      const InverseResult r = solve_inverse(m, p, Wrench::Zero(), *f, {});
      ASSERT_TRUE(r.report.converged()) << r.report.message;
      expect_forward_reaches(m, r, p, Wrench::Zero());
      ++checked;
    }
  EXPECT_EQ(checked, 8);
}

TEST(Inverse, NearestTracksBackToTheEquilibriumsOwnInputs) {
  // A pose reached by known inputs u: with u as the reference, u is optimal
  // (objective 0), and from start inputs near u (tracking, the use `newton`
  // is for) the solver must find u again. From far away `nearest` may stop
  // at another local minimum on the solution set: that is the global
  // search's job.
  const Model m = default_model();
  Inputs u;
  u << -0.05, 0.1, 0.01, -0.05, 0.06, 0.08;
  const ForwardResult f = solve_forward(m, u, Wrench(0.3, -0.5, 0.01), {});
  ASSERT_TRUE(f.report.converged());
  NearestObjective nearest(u, characteristic_length(m));
  InverseSolveOptions o;
  o.solver = "newton";
  o.start_inputs = u + 0.1 * (Inputs() << 0.01, -0.05, -0.005, 0.03, 0.008, -0.04).finished();
  const InverseResult r = solve_inverse(m, f.state.tail<3>(), Wrench(0.3, -0.5, 0.01), nearest, o);
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  EXPECT_LT((r.inputs - u).lpNorm<Eigen::Infinity>(), 1e-6);
  EXPECT_LT(r.objective_value.value(), 1e-10);
  expect_forward_reaches(m, r, f.state.tail<3>(), Wrench(0.3, -0.5, 0.01));
}

TEST(Inverse, UnreachablePoseIsAFailureWithoutAPoint) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  // 0.3 m above the rail: further than a 0.25 m strip reaches, refused
  // before any solve (no tracking step) with the distance.
  const Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  const InverseResult r = solve_inverse(m, Pose(0, 0.3, 0), Wrench::Zero(), nearest, {});
  EXPECT_EQ(r.report.status, SolveStatus::kInfeasible);
  EXPECT_FALSE(r.has_point);
  EXPECT_EQ(r.tracking_steps, 0);
  EXPECT_NE(r.report.message.find("out of reach"), std::string::npos) << r.report.message;
  EXPECT_NE(r.report.message.find("0.3 m"), std::string::npos) << r.report.message;
}

TEST(Inverse, NearlySingularEquationsAreAFailureThatSaysSo) {
  // Just off full stretch (y = 0.25 m = the strip length): the strips are
  // nearly straight, the equations nearly singular and newton's multipliers
  // huge, so a stall there certifies no optimum. It must fail and say why,
  // not claim "optimal to round-off" (f's uncertainty measured 2e-4 to
  // 5e-4 here, by the last digits of the pose, against a cap of
  // 1e-9 (1 + f)).
  const Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  InverseSolveOptions o;
  o.solver = "newton";
  const InverseResult r = solve_inverse(m, Pose(0.02, 0.25, 0.0), Wrench::Zero(), nearest, o);
  EXPECT_EQ(r.report.status, SolveStatus::kNoProgress) << r.report.message;
  EXPECT_NE(r.report.message.find("nearly singular"), std::string::npos) << r.report.message;
}

TEST(Inverse, LimitsThatExcludeTheSolutionAreReported) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  // Prismatic limits of +-1 cm cannot hold the platform 2 cm to the side.
  Model m = default_model();
  m.prismatic_limits = {-0.1, 0.1};
  m.revolute_limits = {-0.01, 0.01};
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  const InverseResult r = solve_inverse(m, Pose(0.02, 0.2, 0.3), Wrench::Zero(), nearest, {});
  EXPECT_FALSE(r.report.converged());
  EXPECT_NE(r.report.message.find("limits"), std::string::npos) << r.report.message;
}

// A known equilibrium whose stiffness serves as an attainable target.
struct Known {
  Model model = default_model();
  Inputs u;
  Pose pose;
  Eigen::Matrix3d K;
};
Known known_equilibrium() {
  Known k;
  k.u << -0.09, 0.1, 0.05, -0.1, 0.02, 0.15;
  const ForwardResult f = solve_forward(k.model, k.u, Wrench::Zero(), {});
  EXPECT_TRUE(f.report.converged() && f.analysis.stiffness) << f.report.message;
  k.pose = f.state.tail<3>();
  k.K = *f.analysis.stiffness;
  return k;
}

// The relative error of K against the target in every direction: the
// largest |eigenvalue - 1| of K_t^-1/2 K K_t^-1/2 (K symmetrised).
double relative_stiffness_error(const Eigen::Matrix3d& K, const Eigen::Matrix3d& target) {
  const Eigen::Matrix3d T = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(target).operatorInverseSqrt();
  const Eigen::Matrix3d M = T * (0.5 * (K + K.transpose())) * T;
  return (Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(M).eigenvalues().array() - 1).abs().maxCoeff();
}

TEST(Inverse, EveryObjectiveRoundTrips) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Known k = known_equilibrium();
  const double l = characteristic_length(k.model);
  std::vector<std::unique_ptr<InverseObjective>> objectives;
  objectives.push_back(make_min_energy_objective());
  objectives.push_back(make_max_stiffness_objective(Eigen::Vector3d(1, 0, 0), l));
  objectives.push_back(make_target_stiffness_objective(k.K));
  int checked = 0;
  for (const Pose& p : {k.pose, Pose(0.01, 0.24, 0.05)})
    for (const auto& objective : objectives) {
      if (objective->name() == "target-stiffness" && p != k.pose) continue;  // the target belongs to k.pose
      SCOPED_TRACE(::testing::Message() << objective->name() << " at " << p.transpose());
      const InverseResult r = solve_inverse(k.model, p, Wrench::Zero(), *objective, {});
      ASSERT_TRUE(r.report.converged()) << r.report.message;
      expect_forward_reaches(k.model, r, p, Wrench::Zero());
      ++checked;
    }
  EXPECT_EQ(checked, 5);
}

TEST(Inverse, AKnownStiffnessIsRecovered) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Known k = known_equilibrium();
  const auto objective = make_target_stiffness_objective(k.K);
  const InverseResult r = solve_inverse(k.model, k.pose, Wrench::Zero(), *objective, {});
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  EXPECT_LT(r.objective_value.value(), 1e-4);
  ASSERT_TRUE(r.equilibrium.analysis.stiffness.has_value());
  // K within 1 % in every direction, measured relative to the target.
  EXPECT_LT(relative_stiffness_error(*r.equilibrium.analysis.stiffness, k.K), 0.01);
  expect_forward_reaches(k.model, r, k.pose, Wrench::Zero());
}

TEST(Inverse, TheSamePoseHoldsLateralStiffnessesTenTimesApart) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  // The reason the manipulator is redundant: same pose, no load, K_xx of
  // the stiffest and the softest input sets found at least 10x apart.
  const Model m = default_model();
  const Pose pose(0.0, 0.23, 0.0);
  const double l = characteristic_length(m);
  const auto stiff = make_max_stiffness_objective(Eigen::Vector3d(1, 0, 0), l);
  Eigen::Matrix3d soft_target = Eigen::Vector3d(100, 20000, 20).asDiagonal();
  const auto soft = make_target_stiffness_objective(soft_target);
  const InverseResult a = solve_inverse(m, pose, Wrench::Zero(), *stiff, {});
  const InverseResult b = solve_inverse(m, pose, Wrench::Zero(), *soft, {});
  ASSERT_TRUE(a.report.converged()) << a.report.message;
  // The soft target may be out of reach: its best point still counts, as long
  // as it is a stable equilibrium at the pose.
  ASSERT_TRUE(b.has_point && b.equilibrium.report.converged()) << b.report.message;
  ASSERT_LT(b.pose_error.lpNorm<Eigen::Infinity>(), 1e-8);
  ASSERT_TRUE(b.equilibrium.analysis.stable);
  expect_forward_reaches(m, a, pose, Wrench::Zero());
  expect_forward_reaches(m, b, pose, Wrench::Zero());
  const double kxx_stiff = (*a.equilibrium.analysis.stiffness)(0, 0), kxx_soft = (*b.equilibrium.analysis.stiffness)(0, 0);
  EXPECT_GT(kxx_stiff / kxx_soft, 10.0) << kxx_stiff << " vs " << kxx_soft;
}

TEST(Inverse, AnUnattainableTargetIsReportedWithItsBestPoint) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Known k = known_equilibrium();
  const auto objective = make_target_stiffness_objective(1e6 * Eigen::Matrix3d::Identity());
  const InverseResult r = solve_inverse(k.model, k.pose, Wrench::Zero(), *objective, {});
  EXPECT_FALSE(r.report.converged());
  EXPECT_EQ(r.report.status, SolveStatus::kInfeasible);
  EXPECT_TRUE(r.has_point);
  EXPECT_GT(r.objective_value.value(), 1e-2);
  EXPECT_NE(r.report.message.find("not attainable"), std::string::npos) << r.report.message;
}

}  // namespace
}  // namespace ppcm
