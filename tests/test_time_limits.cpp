// Deadlines (--time-limit) and early refusals: every backend stops at a
// deadline that has passed and says so (kTimeLimit), the drivers return no
// answer or the best point so far, and inputs or poses no configuration can
// reach are refused before any solve.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/inverse_objectives.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/registry.hpp"
#include "ppcm/solvers/stiffness_range.hpp"

namespace ppcm {
namespace {

Deadline passed_deadline() {
  Deadline d;
  d.at = Deadline::Clock::now() - std::chrono::seconds(1);
  return d;
}

const Inputs kLoadedInputs = (Inputs() << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2).finished();
const Wrench kLoad(1, -2, 0.05);

TEST(Deadline, NoneNeverPassesAndOneInTheFutureDoesInTime) {
  const Deadline none;
  EXPECT_TRUE(none.none());
  EXPECT_FALSE(none.passed());
  EXPECT_TRUE(std::isinf(none.remaining_s()));
  EXPECT_TRUE(Deadline::in(0).none());
  EXPECT_TRUE(Deadline::in(INFINITY).none());
  const Deadline soon = Deadline::in(0.01);
  EXPECT_FALSE(soon.none());
  EXPECT_LE(soon.remaining_s(), 0.01);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_TRUE(soon.passed());
  EXPECT_EQ(soon.remaining_s(), 0.0);
}

// From the straight state at a far pose (as the iteration-limit test of
// test_backends.cpp), which no backend solves before its first check.
TEST(TimeLimit, EveryForwardBackendStopsAtAPassedDeadline) {
  const Model m = default_model();
  const ForwardEquilibrium p(m, kLoadedInputs, kLoad);
  int checked = 0;
  for (const std::string& name : forward_backend_names()) {
    ForwardBackendOptions o = forward_backend(name).defaults;
    o.deadline = passed_deadline();
    Eigen::VectorXd x = p.straight_state(Pose(0.05, 0.2, 0.3));
    const SolveReport rep = make_forward_backend(name, o)->solve(p, &x);
    EXPECT_EQ(rep.status, SolveStatus::kTimeLimit) << name << ": " << rep.message;
    EXPECT_NE(rep.message.find("time limit"), std::string::npos) << name << ": " << rep.message;
    ++checked;
  }
  EXPECT_EQ(checked, int(forward_backend_names().size()));
  EXPECT_GE(checked, 2);
}

// From a feasible point at a pose (not the optimum of `nearest` to another
// reference), so that each backend has work left when it first checks.
TEST(TimeLimit, EveryInverseBackendStopsAtAPassedDeadline) {
  const Model m = default_model();
  const ForwardResult f = solve_forward(m, kLoadedInputs, kLoad, {});
  ASSERT_TRUE(f.report.converged()) << f.report.message;
  const InverseEquilibrium problem(make_manipulator(m), f.shape->pose, kLoad);
  const NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  int checked = 0;
  for (const std::string& name : inverse_backend_names()) {
    InverseBackendOptions o;
    o.deadline = passed_deadline();
    const auto backend = make_inverse_backend(name, o);
    if (!backend->supports(nearest)) continue;
    Eigen::VectorXd y = problem.pack(kLoadedInputs, f.state);
    const SolveReport rep = backend->solve(problem, nearest, &y);
    EXPECT_EQ(rep.status, SolveStatus::kTimeLimit) << name << ": " << rep.message;
    ++checked;
  }
  EXPECT_GE(checked, 1);
  std::cout << "[time limit] " << checked << " inverse backends stopped at the deadline\n";
}

TEST(TimeLimit, AForwardSolvePastItsDeadlineHasNoEquilibrium) {
  const Model m = default_model();
  ForwardSolveOptions o;
  o.deadline = passed_deadline();
  const ForwardResult r = solve_forward(m, kLoadedInputs, kLoad, o);
  EXPECT_EQ(r.report.status, SolveStatus::kTimeLimit) << r.report.message;
  EXPECT_FALSE(r.has_equilibrium());
  // The question itself has an answer: the deadline is why there is none.
  EXPECT_TRUE(solve_forward(m, kLoadedInputs, kLoad, {}).report.converged());
}

TEST(TimeLimit, InverseSolvesPastTheirDeadlineSaySoWithoutAnAnswer) {
  const Model m = default_model();
  const Pose pose(0.01, 0.24, 0.05);
  InverseSolveOptions o;
  o.solver = "newton";
  o.deadline = passed_deadline();
  const NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  const InverseResult local = solve_inverse(m, pose, Wrench::Zero(), nearest, o);
  EXPECT_EQ(local.report.status, SolveStatus::kTimeLimit) << local.report.message;
  EXPECT_FALSE(local.has_point);
  // Globally (a stiffness objective): the sampling starts nothing.
  ObjectiveArguments args;
  args.direction = Eigen::Vector3d::UnitX();
  const auto stiff = make_objective("max-stiffness", m, args);
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  o.solver = "";
  clear_redundancy_cache();  // a sampling of this pose cached by an earlier test in this process would be reused
  const InverseResult global = solve_inverse(m, pose, Wrench::Zero(), *stiff, o);
  EXPECT_EQ(global.report.status, SolveStatus::kTimeLimit) << global.report.message;
  ASSERT_TRUE(global.global.has_value());
  EXPECT_TRUE(global.global->time_limit_reached);
  EXPECT_FALSE(global.global->sampling->complete);
}

// With a deadline mid-search, the answer is the best stable sample found so
// far: an exact equilibrium at the pose, within the limits.
TEST(TimeLimit, AGlobalSearchCutShortReturnsAStableSampleAtThePose) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Model m = default_model();
  const Pose pose(0.01, 0.24, 0.05);
  ObjectiveArguments args;
  args.direction = Eigen::Vector3d::UnitX();
  const auto stiff = make_objective("max-stiffness", m, args);
  clear_redundancy_cache();
  // The whole search's time less its sampling's, then the same search again
  // on the cached sampling with a limit a tenth of the way into its
  // refinement and polish. (A limit after 1.5 x the sampling's time, with a
  // fresh sampling, came too late once the O(n) compliance gradient made the
  // refinement short, and the sampling's own noise moved it about.)
  const auto t0 = std::chrono::steady_clock::now();
  const InverseResult full = solve_inverse(m, pose, Wrench::Zero(), *stiff, {});
  const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(full.global.has_value());
  const double refine_s = std::max(0.0, total_s - full.global->sampling->time_s);
  InverseSolveOptions o;
  o.global.use_cache = true;  // the first solve's sampling
  o.deadline = Deadline::in(0.1 * refine_s);
  const InverseResult r = solve_inverse(m, pose, Wrench::Zero(), *stiff, o);
  if (r.report.status != SolveStatus::kTimeLimit) {
    GTEST_SKIP() << "the search ended before the deadline (" << to_string(r.report.status) << "): nothing to check";
  }
  if (!r.has_point) GTEST_SKIP() << "the deadline came before a stable sample: " << r.report.message;
  check_inputs(m, r.inputs);
  const InverseEquilibrium problem(make_manipulator(m), pose, Wrench::Zero());
  Eigen::VectorXd res;
  ForwardData data = problem.make_data();
  ASSERT_TRUE(problem.evaluate(r.y, &res, nullptr, data));
  EXPECT_LT(res.lpNorm<Eigen::Infinity>(), 1e-8);  // the chart's projection tolerance, with room
  EXPECT_TRUE(analyze_inverse_point(problem, r.y).stable);
}

TEST(TimeLimit, StiffnessRangeDoesNoDirectionAfterItsDeadline) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, stiffness_range's polish (PPCM_WITH_IPOPT=OFF)";
  const Model m = default_model();
  StiffnessRangeOptions o;
  o.deadline = passed_deadline();
  const StiffnessRangeResult r =
      stiffness_range(m, Pose(0.01, 0.24, 0.05), Wrench::Zero(), {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()}, o);
  EXPECT_EQ(r.report.status, SolveStatus::kTimeLimit) << r.report.message;
  ASSERT_EQ(r.directions.size(), 2u);
  for (const DirectionRange& d : r.directions) EXPECT_FALSE(d.found);
}

// A model whose rails are long enough to pull two bases farther apart than
// their strips and platform can span.
Model long_rails() {
  Model m = default_model();
  m.prismatic_limits.min = -1.5;
  m.prismatic_limits.max = 1.5;
  return m;
}

TEST(Reach, InputsWhoseBasesAreTooFarApartAreRefusedBeforeAnySolve) {
  const Model m = long_rails();
  // The contract, computed here from the model: bases i and j at most
  // L_i + L_j (plus 1e-3 of slack) + |a_i - a_j| apart.
  auto span = [&](int i, int j) {
    return (m.strips[i].length + m.strips[j].length) * (1 + 1e-3) + (m.attachments[i] - m.attachments[j]).norm();
  };
  auto gap = [&](const Inputs& u, int i, int j) {
    return (m.rails[i].origin + u(2 * i) * m.rails[i].direction - m.rails[j].origin - u(2 * j) * m.rails[j].direction)
        .norm();
  };
  Inputs u = straight_configuration(m).inputs;
  // Move base 3 along its rail until it is just past its reach of base 1.
  const double d = m.rails[2].direction.dot(m.rails[2].origin - m.rails[0].origin) >= 0 ? 1.0 : -1.0;
  while (gap(u, 0, 2) <= span(0, 2)) u(4) += 1e-4 * d;
  std::string why;
  EXPECT_FALSE(inputs_within_reach(m, u, &why));
  EXPECT_NE(why.find("strips 1 and 3"), std::string::npos) << why;
  const ForwardResult r = solve_forward(m, u, Wrench::Zero(), {});
  EXPECT_EQ(r.report.status, SolveStatus::kInfeasible);
  EXPECT_EQ(r.report.iterations, 0);
  EXPECT_FALSE(r.has_equilibrium());
  EXPECT_NE(r.report.message.find("out of reach"), std::string::npos) << r.report.message;
  // One step back, and the pair is within reach again.
  u(4) -= 2e-4 * d;
  EXPECT_TRUE(inputs_within_reach(m, u, &why)) << why;
}

TEST(Reach, EveryEquilibriumFoundIsWithinReach) {
  // Necessary conditions: an input set the forward solve answers, or a pose
  // it reaches, must pass them (here over the test configurations).
  const Model m = default_model();
  int checked = 0;
  for (const Inputs& u : {Inputs(kLoadedInputs), Inputs(straight_configuration(m).inputs),
                          Inputs((Inputs() << -0.1, 0.5, -0.01, 0.2, 0.07, 0.1).finished()),
                          Inputs((Inputs() << 0.01, -0.2, 0.06, 0.3, -0.05, -0.1).finished())}) {
    const ForwardResult r = solve_forward(m, u, Wrench::Zero(), {});
    ASSERT_TRUE(r.report.converged()) << r.report.message;
    std::string why;
    EXPECT_TRUE(inputs_within_reach(m, u, &why)) << why;
    EXPECT_TRUE(pose_within_reach(m, r.shape->pose, &why)) << why;
    ++checked;
  }
  EXPECT_EQ(checked, 4);
}

}  // namespace
}  // namespace ppcm
