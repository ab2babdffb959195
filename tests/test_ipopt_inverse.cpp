// The `ipopt` inverse backend, through its own factory: the sparsity it hands
// to Ipopt against the dense Jacobian, round trips for every objective, the
// nearest optimum against the Gauss-Newton `newton` backend, a known
// stiffness recovered (checked by the equilibrium analysis, not by the
// objective's own code), the stiffness along x raised, an unattainable
// target and an iteration limit reported as what they are.
//
// Debian's Ipopt runs MUMPS, which is not thread-safe: every solve here runs
// on the test's own thread, one after another.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "ppcm/problems/inverse_program.hpp"
#include "ppcm/solvers/registry.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/inverse_solve.hpp"

namespace ppcm {
namespace {

const std::vector<Pose> kPoses = {Pose(0.01, 0.24, 0.05), Pose(-0.02, 0.235, -0.1), Pose(0.0, 0.23, 0.0)};

double residual_inf(const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  ForwardData data = problem.make_data();
  Eigen::VectorXd r;
  EXPECT_TRUE(problem.evaluate(y, &r, nullptr, data));
  return r.lpNorm<Eigen::Infinity>();
}

bool within_limits(const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  Eigen::VectorXd lower, upper;
  problem.bounds(&lower, &upper);
  return (y.array() >= lower.array()).all() && (y.array() <= upper.array()).all();
}

double objective_at(const InverseObjective& objective, const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  double f = HUGE_VAL;
  EXPECT_TRUE(objective.evaluate(problem, y, &f, nullptr));
  return f;
}

// A feasible start at the pose: solve_inverse's default (pose tracking from
// home, then Gauss-Newton `nearest` to the home inputs).
Eigen::VectorXd feasible_start(const Model& m, const Pose& pose) {
  NearestObjective home(straight_configuration(m).inputs, characteristic_length(m));
  const InverseResult r = solve_inverse(m, pose, Wrench::Zero(), home, {});
  EXPECT_TRUE(r.report.converged()) << r.report.message;
  return r.y;
}

// The round trip: the inputs of y, solved forward by `newton` from y's own
// state, stay at the asked pose. Also returns the equilibrium's analysis.
EquilibriumAnalysis round_trip(const InverseEquilibrium& problem, const Eigen::VectorXd& y) {
  const ForwardEquilibrium forward = problem.forward_at(problem.inputs_of(y));
  Eigen::VectorXd x = problem.forward_state_of(y);
  const SolveReport rep = make_forward_backend("newton")->solve(forward, &x);
  EXPECT_TRUE(rep.converged()) << rep.message;
  // y's residual is <= 1e-9 (measured <= 1e-13), the forward Jacobian's
  // inverse ~1e2 here: the pose moves by far less than 1e-8.
  EXPECT_LT((x.segment<3>(forward.layout().pose()) - problem.pose()).lpNorm<Eigen::Infinity>(), 1e-8);
  return analyze_forward_state(forward, x);
}

double thread_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// solve_inverse picks `ipopt` by name once the registry knows it.
bool ipopt_is_registered() {
  const auto names = inverse_backend_names();
  return std::find(names.begin(), names.end(), "ipopt") != names.end();
}

// --- the Jacobian's sparsity -------------------------------------------------

// Every entry of the dense Jacobian outside the structure handed to Ipopt is
// exactly zero (the structure is by construction, not by value), at a
// feasible bent state and at a perturbed, non-feasible one, with and without
// axial joints; no entry is listed twice.
TEST(IpoptInverse, JacobianStructureCoversEveryNonzero) {
  for (const bool axial : {false, true}) {
    SCOPED_TRACE(axial ? "axial joints" : "revolute joints");
    Model m = default_model();
    m.discretization.segments = axial ? 6 : 20;
    m.discretization.axial_compliance = axial;
    const Pose pose = kPoses[0];
    const InverseEquilibrium problem(m, pose, Wrench(0.3, -0.5, 0.01));
    const InverseLayout& L = problem.layout();
    const auto objective = make_min_energy_objective();
    const InverseProgram program(problem, *objective, 1e-9);
    const auto& structure = program.jacobian_structure();
    const std::set<std::pair<int, int>> listed(structure.begin(), structure.end());
    EXPECT_EQ(listed.size(), structure.size());
    const int np = L.np;
    EXPECT_EQ(static_cast<int>(structure.size()), 3 * (3 * (2 + np) + 5 * np + np * (np + 1) / 2) + 9);
    Eigen::VectorXd y = problem.pack(straight_configuration(m).inputs,
                                     guess_state(problem.forward_at(straight_configuration(m).inputs), pose));
    for (int trial = 0; trial < 2; ++trial) {
      ForwardData data = problem.make_data();
      Eigen::VectorXd r;
      Eigen::MatrixXd J;
      ASSERT_TRUE(problem.evaluate(y, &r, &J, data));
      ASSERT_EQ(J.rows(), L.num_constraints());
      ASSERT_EQ(J.cols(), L.size());
      int nonzero_listed = 0;
      for (int i = 0; i < J.rows(); ++i)
        for (int k = 0; k < J.cols(); ++k) {
          const bool is_listed = listed.count({i, k}) > 0;
          if (!is_listed) {
            EXPECT_EQ(J(i, k), 0.0) << "row " << i << ", column " << k;
          }
          nonzero_listed += is_listed && J(i, k) != 0.0;
        }
      // With nonzero wrenches nearly every listed entry is nonzero too: the
      // structure is not padded (measured 1134 of 1137; with axial joints
      // 81 %, since a prismatic joint moves no direction, so the rows of
      // axial joints and the closure's angle row do not depend on it).
      // Without wrenches K_J = 0, and so are the joint rows' off-diagonals.
      if (trial == 1) {
        EXPECT_GT(nonzero_listed, (axial ? 0.75 : 0.99) * static_cast<double>(structure.size()));
      }
      Eigen::VectorXd wiggle = Eigen::VectorXd::LinSpaced(L.size(), -1.0, 1.0);
      y += 0.05 * wiggle.array().sin().matrix();
      y.segment(L.wrench(0), 9) += Eigen::VectorXd::Constant(9, 0.7);  // wrenches enter the joint rows
    }
  }
}

// --- every objective ------------------------------------------------------------

// Each objective, from a feasible start at three poses: converged, feasible
// to the tolerance, within the limits, no worse than the start, and the
// inputs found hold the pose in a forward solve.
TEST(IpoptInverse, EveryObjectiveConvergesAndRoundTrips) {
  const Model m = default_model();
  const double l = characteristic_length(m);
  NearestObjective nearest(straight_configuration(m).inputs, l);
  const auto min_energy = make_min_energy_objective();
  const auto stiff_x = make_max_stiffness_objective(Eigen::Vector3d::UnitX(), l);
  auto backend = make_inverse_backend("ipopt", InverseBackendOptions{});
  EXPECT_EQ(backend->name(), "ipopt");
  for (const Pose& pose : kPoses) {
    SCOPED_TRACE(::testing::Message() << "pose " << pose.transpose());
    const InverseEquilibrium problem(m, pose, Wrench::Zero());
    const Eigen::VectorXd start = feasible_start(m, pose);
    // A target that differs from the start's stiffness: 1.3 times it.
    const EquilibriumAnalysis at_start = round_trip(problem, start);
    ASSERT_TRUE(at_start.stiffness.has_value());
    const auto target = make_target_stiffness_objective(1.3 * *at_start.stiffness);
    for (const InverseObjective* objective :
         std::vector<const InverseObjective*>{&nearest, min_energy.get(), stiff_x.get(), target.get()}) {
      SCOPED_TRACE(objective->name());
      ASSERT_TRUE(backend->supports(*objective));
      Eigen::VectorXd y = start;
      const SolveReport rep = backend->solve(problem, *objective, &y);
      ASSERT_TRUE(rep.converged()) << rep.message;
      EXPECT_EQ(rep.solver, "ipopt");
      EXPECT_LE(rep.residual_inf, 1e-9);
      EXPECT_LE(residual_inf(problem, y), 1e-9);
      EXPECT_TRUE(within_limits(problem, y));
      EXPECT_EQ(static_cast<int>(rep.history.size()), rep.iterations);
      // The history's last record is |r|_inf at the last iterate, the point returned.
      if (!rep.history.empty()) {
        EXPECT_NEAR(rep.history.back().residual_inf, rep.residual_inf, 1e-12);
      }
      // Ipopt's path leaves the feasible set, so the objective need not
      // fall monotonically, but its end is a local minimum from a start
      // that is not one (or is): no worse than the start, up to round-off.
      EXPECT_LE(objective_at(*objective, problem, y), objective_at(*objective, problem, start) + 1e-12);
      round_trip(problem, y);
    }
  }
}

// --- against the Gauss-Newton backend --------------------------------------------

// `nearest` from the same feasible start (the least-energy point at the pose,
// away from the nearest optimum) by both backends. Both stop at a local KKT
// point of the same minimum: Ipopt at a relative stationarity of 1e-8,
// `newton` when its tangent step is below 1e-10 (or 1e-7 at round-off), so
// both inputs lie within ~1e-7 of the minimiser (measured 2e-8 apart) and
// the objective, quadratic there, within ~1e-12 (measured <= 4e-13): 1e-10
// relative leaves room and still catches a different local minimum.
TEST(IpoptInverse, NearestAgreesWithTheNewtonBackend) {
  const Model m = default_model();
  const Inputs reference = straight_configuration(m).inputs;
  NearestObjective nearest(reference, characteristic_length(m));
  const auto min_energy = make_min_energy_objective();
  auto ipopt = make_inverse_backend("ipopt", InverseBackendOptions{});
  auto newton = make_inverse_backend("newton", {});
  for (const Pose& pose : kPoses) {
    SCOPED_TRACE(::testing::Message() << "pose " << pose.transpose());
    const InverseEquilibrium problem(m, pose, Wrench::Zero());
    Eigen::VectorXd start = feasible_start(m, pose);
    ASSERT_TRUE(ipopt->solve(problem, *min_energy, &start).converged());
    Eigen::VectorXd y_ipopt = start, y_newton = start;
    const SolveReport a = ipopt->solve(problem, nearest, &y_ipopt);
    const SolveReport b = newton->solve(problem, nearest, &y_newton);
    ASSERT_TRUE(a.converged()) << a.message;
    ASSERT_TRUE(b.converged()) << b.message;
    const double fa = objective_at(nearest, problem, y_ipopt), fb = objective_at(nearest, problem, y_newton);
    EXPECT_NEAR(fa, fb, 1e-10 * std::max(1.0, fb));
    EXPECT_LT(fa, objective_at(nearest, problem, start));
    EXPECT_LT((y_ipopt.head<6>() - y_newton.head<6>()).lpNorm<Eigen::Infinity>(), 1e-6);
  }
}

// --- stiffness ------------------------------------------------------------------------

// A stiffness that some inputs attain: K_t of the equilibrium at known
// inputs u_t, asked for at that equilibrium's pose from the `nearest` start
// there. The objective must reach ~0 (measured <= 1e-15) and the achieved
// stiffness, from the equilibrium analysis of the forward round trip,
// satisfy |K_t^-1/2 K K_t^-1/2 - I|_F <= 1e-2 (every relative error within 1 %).
TEST(IpoptInverse, RecoversAnAttainableTargetStiffness) {
  const Model m = default_model();
  NearestObjective home(straight_configuration(m).inputs, characteristic_length(m));
  auto backend = make_inverse_backend("ipopt", InverseBackendOptions{});
  for (const Pose& pose : kPoses) {
    SCOPED_TRACE(::testing::Message() << "near pose " << pose.transpose());
    const InverseResult near = solve_inverse(m, pose, Wrench::Zero(), home, {});
    ASSERT_TRUE(near.report.converged()) << near.report.message;
    const Inputs u_t = near.inputs + (Inputs() << 0.005, 0.05, -0.004, 0.03, 0.003, -0.04).finished();
    const ForwardResult known = solve_forward(m, u_t, Wrench::Zero(), {});
    ASSERT_TRUE(known.report.converged()) << known.report.message;
    ASSERT_TRUE(known.analysis.stiffness.has_value());
    const Eigen::Matrix3d K_t = *known.analysis.stiffness;
    const Pose pose_t = known.state.tail<3>();
    const auto target = make_target_stiffness_objective(K_t);

    const InverseEquilibrium problem(m, pose_t, Wrench::Zero());
    Eigen::VectorXd y = feasible_start(m, pose_t);
    const double f_start = objective_at(*target, problem, y);
    const SolveReport rep = backend->solve(problem, *target, &y);
    ASSERT_TRUE(rep.converged()) << rep.message;
    EXPECT_GT(f_start, 1e-4);  // the start does not meet the target already
    EXPECT_LT(objective_at(*target, problem, y), 1e-8);
    const EquilibriumAnalysis achieved = round_trip(problem, y);
    ASSERT_TRUE(achieved.stable);
    ASSERT_TRUE(achieved.stiffness.has_value());
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(K_t);
    const Eigen::Matrix3d T = eig.operatorInverseSqrt();
    EXPECT_LT((T * *achieved.stiffness * T - Eigen::Matrix3d::Identity()).norm(), 1e-2);
  }
}

// The largest stiffness along x (least compliance C_xx) at a pose against
// the `nearest` inputs there: C_xx falls, so the stiffness along x with the
// other directions free (1/C_xx) rises, and with it K_xx (>= 1/C_xx).
TEST(IpoptInverse, MaxStiffnessAlongXBeatsNearest) {
  const Model m = default_model();
  const auto stiff_x = make_max_stiffness_objective(Eigen::Vector3d::UnitX(), characteristic_length(m));
  auto backend = make_inverse_backend("ipopt", InverseBackendOptions{});
  for (const Pose& pose : kPoses) {
    SCOPED_TRACE(::testing::Message() << "pose " << pose.transpose());
    const InverseEquilibrium problem(m, pose, Wrench::Zero());
    Eigen::VectorXd y = feasible_start(m, pose);
    const EquilibriumAnalysis nearest = round_trip(problem, y);
    const SolveReport rep = backend->solve(problem, *stiff_x, &y);
    ASSERT_TRUE(rep.converged()) << rep.message;
    const EquilibriumAnalysis stiffest = round_trip(problem, y);
    EXPECT_TRUE(stiffest.stable);
    ASSERT_TRUE(nearest.stiffness && stiffest.stiffness);
    // A real gain, not round-off: 1/C_xx measured 1.18-1.33 times that of
    // `nearest`, K_xx 1.2-1.7 times.
    EXPECT_GT(1.0 / stiffest.compliance(0, 0), 1.1 / nearest.compliance(0, 0));
    EXPECT_GT((*stiffest.stiffness)(0, 0), (*nearest.stiffness)(0, 0));
  }
}

// A target far beyond the attainable (1e6 N/m, 1e6 N m/rad): the backend ends
// at its best point (feasible, within the limits) whose objective stays far
// from 0; it may call that converged (it is the optimum), and solve_inverse
// then reports the request as not met.
TEST(IpoptInverse, UnattainableTargetEndsAtABestPointThatMissesIt) {
  const Model m = default_model();
  const Pose pose = kPoses[0];
  const InverseEquilibrium problem(m, pose, Wrench::Zero());
  const auto target = make_target_stiffness_objective(1e6 * Eigen::Matrix3d::Identity());
  auto backend = make_inverse_backend("ipopt", InverseBackendOptions{});
  Eigen::VectorXd y = feasible_start(m, pose);
  const SolveReport rep = backend->solve(problem, *target, &y);
  EXPECT_FALSE(rep.message.empty());
  EXPECT_LE(residual_inf(problem, y), 1e-9);
  EXPECT_TRUE(within_limits(problem, y));
  // K <= ~5e4 N/m and ~40 N m/rad against 1e6: a relative error near 1 in
  // each direction, f near 3 (measured 2.89).
  EXPECT_GT(objective_at(*target, problem, y), 1.0);
  if (ipopt_is_registered()) {
    InverseSolveOptions o;
    o.solver = "ipopt";
    const InverseResult r = solve_inverse(m, pose, Wrench::Zero(), *target, o);
    EXPECT_FALSE(r.report.converged()) << r.report.message;
    EXPECT_TRUE(r.has_point);
    EXPECT_GT(r.objective_value.value(), 1.0);
  }
}

// Two iterations are not enough for `min-energy` (it needs ~9): not
// converged, the iteration limit named, and the point returned is the best
// feasible one met (the start, or better).
TEST(IpoptInverse, IterationLimitIsReportedAsNotConverged) {
  const Model m = default_model();
  const Pose pose = kPoses[1];
  const InverseEquilibrium problem(m, pose, Wrench::Zero());
  const auto min_energy = make_min_energy_objective();
  InverseBackendOptions o;
  o.max_iterations = 2;
  auto backend = make_inverse_backend("ipopt", InverseBackendOptions(o));
  const Eigen::VectorXd start = feasible_start(m, pose);
  Eigen::VectorXd y = start;
  const SolveReport rep = backend->solve(problem, *min_energy, &y);
  EXPECT_FALSE(rep.converged());
  EXPECT_EQ(rep.status, SolveStatus::kIterationLimit) << to_string(rep.status);
  EXPECT_NE(rep.message.find("Maximum_Iterations_Exceeded"), std::string::npos) << rep.message;
  EXPECT_EQ(rep.iterations, 2);
  EXPECT_LE(residual_inf(problem, y), 1e-9);
  EXPECT_LE(rep.residual_inf, 1e-9);
  EXPECT_TRUE(within_limits(problem, y));
  EXPECT_LE(objective_at(*min_energy, problem, y), objective_at(*min_energy, problem, start));
}

TEST(IpoptInverse, RefusesInvalidOptionsAndStartsWithAMessage) {
  const Model m = default_model();
  const InverseEquilibrium problem(m, kPoses[0], Wrench::Zero());
  const auto min_energy = make_min_energy_objective();
  InverseBackendOptions bad;
  bad.max_iterations = 0;
  Eigen::VectorXd y = Eigen::VectorXd::Zero(problem.layout().size());
  SolveReport rep = make_inverse_backend("ipopt", InverseBackendOptions(bad))->solve(problem, *min_energy, &y);
  EXPECT_EQ(rep.status, SolveStatus::kInvalidOptions);
  EXPECT_FALSE(rep.message.empty());
  Eigen::VectorXd short_y = Eigen::VectorXd::Zero(3);
  rep = make_inverse_backend("ipopt", InverseBackendOptions{})->solve(problem, *min_energy, &short_y);
  EXPECT_EQ(rep.status, SolveStatus::kInvalidOptions);
}

// stop_when_feasible: a feasible start is returned at once; a slightly
// infeasible one is made feasible and returned as soon as it is.
TEST(IpoptInverse, StopsWhenFeasibleIfAsked) {
  const Model m = default_model();
  const Pose pose = kPoses[0];
  const InverseEquilibrium problem(m, pose, Wrench::Zero());
  const auto min_energy = make_min_energy_objective();
  InverseBackendOptions o;
  o.stop_when_feasible = true;
  auto backend = make_inverse_backend("ipopt", InverseBackendOptions(o));
  const Eigen::VectorXd start = feasible_start(m, pose);
  Eigen::VectorXd y = start;
  SolveReport rep = backend->solve(problem, *min_energy, &y);
  ASSERT_TRUE(rep.converged()) << rep.message;
  EXPECT_EQ(rep.iterations, 0);
  EXPECT_EQ(y, start);
  y = start;
  y.segment(problem.layout().theta(1), problem.layout().np).array() += 1e-4;
  ASSERT_GT(residual_inf(problem, y), 1e-6);
  rep = backend->solve(problem, *min_energy, &y);
  ASSERT_TRUE(rep.converged()) << rep.message;
  EXPECT_GT(rep.iterations, 0);
  EXPECT_LE(residual_inf(problem, y), 1e-9);
}

// --- timing (measured, reported; not asserted on a shared machine) ----------------

// n = 20: each objective from the feasible start (minimum thread CPU time of
// three runs), and target-stiffness from a cold start: the whole
// solve_inverse (pose tracking, ipopt, round trip, analysis) once `ipopt` is
// registered, else pose tracking with `nearest` followed by this backend.
TEST(IpoptInverse, TimesPerObjective) {
  const Model m = default_model();
  const double l = characteristic_length(m);
  NearestObjective home(straight_configuration(m).inputs, l);
  const auto min_energy = make_min_energy_objective();
  const auto stiff_x = make_max_stiffness_objective(Eigen::Vector3d::UnitX(), l);
  auto backend = make_inverse_backend("ipopt", InverseBackendOptions{});
  for (const Pose& pose : kPoses) {
    const InverseEquilibrium problem(m, pose, Wrench::Zero());
    const InverseResult near = solve_inverse(m, pose, Wrench::Zero(), home, {});
    ASSERT_TRUE(near.report.converged());
    const auto target = make_target_stiffness_objective(1.3 * *near.equilibrium.analysis.stiffness);
    std::printf("[ timing ] pose (%g, %g, %g), CPU ms:", pose(0), pose(1), pose(2));
    for (const InverseObjective* objective :
         std::vector<const InverseObjective*>{&home, min_energy.get(), stiff_x.get(), target.get()}) {
      double best = HUGE_VAL;
      int iterations = 0;
      for (int run = 0; run < 3; ++run) {
        Eigen::VectorXd y = near.y;
        const double t0 = thread_cpu_seconds();
        const SolveReport rep = backend->solve(problem, *objective, &y);
        best = std::min(best, thread_cpu_seconds() - t0);
        iterations = rep.iterations;
        EXPECT_TRUE(rep.converged()) << objective->name() << ": " << rep.message;
      }
      std::printf(" %s %.1f (%d it)", objective->name().c_str(), 1e3 * best, iterations);
    }
    double cold = HUGE_VAL, cold_wall = HUGE_VAL;
    for (int run = 0; run < 3; ++run) {
      const double t0 = thread_cpu_seconds();
      const auto w0 = std::chrono::steady_clock::now();
      if (ipopt_is_registered()) {
        const InverseResult r = solve_inverse(m, pose, Wrench::Zero(), *target, {});
        EXPECT_EQ(r.report.solver, "ipopt");
        EXPECT_TRUE(r.has_point) << r.report.message;
      } else {
        Eigen::VectorXd y = solve_inverse(m, pose, Wrench::Zero(), home, {}).y;
        EXPECT_TRUE(backend->solve(problem, *target, &y).converged());
      }
      cold = std::min(cold, thread_cpu_seconds() - t0);
      cold_wall = std::min(cold_wall, std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count());
    }
    std::printf(" | target-stiffness cold%s %.1f (wall %.1f)\n", ipopt_is_registered() ? " (solve_inverse)" : "",
                1e3 * cold, 1e3 * cold_wall);
  }
}

}  // namespace
}  // namespace ppcm
