// The wrench chart (problems/wrench_chart.hpp): its explicit shooting from
// the clamp must reproduce an equilibrium the forward Newton found (the
// strip shape, the inputs, bases on the rails), and its Jacobians must match
// central differences. Then the sampling built on it: every sample is an
// equilibrium of the inverse problem, and the known equilibrium's inputs
// are among the samples' neighbourhood.
#include <cmath>

#include <gtest/gtest.h>

#include "finite_differences.hpp"

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/problems/wrench_chart.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/redundancy_sampling.hpp"

namespace {

using namespace ppcm;
using Eigen::VectorXd;

struct Known {
  std::shared_ptr<const Manipulator> manipulator;
  Inputs inputs;
  Wrench load;
  Pose pose;
  VectorXd y;  // inverse unknowns
};

// A bent, loaded, stable equilibrium by the forward solve.
Known known_equilibrium(bool axial) {
  Model model = default_model();
  model.discretization.axial_compliance = axial;
  Known k;
  k.manipulator = make_manipulator(model);
  k.inputs << -0.07, 0.15, 0.01, -0.1, 0.06, 0.25;
  k.load << 0.4, -1.2, 0.02;
  const ForwardResult r = solve_forward(k.manipulator, k.inputs, k.load, {});
  EXPECT_TRUE(r.report.converged()) << r.report.message;
  const ForwardLayout FL{model.passive_joints_per_limb()};
  k.pose = r.state.segment<3>(FL.pose());
  InverseEquilibrium problem(k.manipulator, k.pose, k.load);
  k.y = problem.pack(k.inputs, r.state);
  return k;
}

// The forward Newton converges to 1e-10 in its residual (N, N m, m): the
// shooting from its wrenches reproduces its state to ~1e-9 (the joint angles
// are ~0.1 rad, a residual of 1e-10 N m over EI/l = 1.7 N m per rad).
void expect_shooting_reproduces(bool axial) {
  const Known k = known_equilibrium(axial);
  const WrenchChart chart(k.manipulator, k.pose, k.load);
  ChartPoint p = chart.make_point();
  const ChartWrenches z = chart.wrenches_of(k.y);
  ASSERT_TRUE(chart.shoot(z, false, &p));
  EXPECT_LT(p.offsets.lpNorm<Eigen::Infinity>(), 1e-9);
  EXPECT_LT((p.inputs - k.inputs).lpNorm<Eigen::Infinity>(), 1e-8);
  const VectorXd y = chart.inverse_unknowns(z, p);
  EXPECT_LT((y - k.y).lpNorm<Eigen::Infinity>(), 1e-8);
  // The inverse problem's own constraints hold at the shot point.
  InverseEquilibrium problem(k.manipulator, k.pose, k.load);
  ForwardData data = problem.make_data();
  VectorXd c(problem.layout().num_constraints());
  ASSERT_TRUE(problem.evaluate(y, &c, nullptr, data));
  EXPECT_LT(c.lpNorm<Eigen::Infinity>(), 1e-8);
}

TEST(WrenchChart, ShootingReproducesAForwardEquilibrium) { expect_shooting_reproduces(false); }
TEST(WrenchChart, ShootingReproducesAForwardEquilibriumWithAxialCompliance) { expect_shooting_reproduces(true); }

// The chart's O(n) compliance against the dense analysis of the same
// equilibrium (two derivations: implicit differentiation of the shooting,
// and the reduced Hessian of the energy form). Entries span 1e-5..1e-1 m/N;
// both are exact up to round-off in solves of condition ~1e6: 1e-7 relative
// to the largest entry.
TEST(WrenchChart, ComplianceMatchesTheAnalysis) {
  for (bool axial : {false, true}) {
    const Known k = known_equilibrium(axial);
    const WrenchChart chart(k.manipulator, k.pose, k.load);
    ChartPoint p = chart.make_point();
    const ChartWrenches z = chart.wrenches_of(k.y);
    ASSERT_TRUE(chart.shoot(z, true, &p));
    Eigen::Matrix3d C;
    ASSERT_TRUE(chart.compliance(p, &C));
    const InverseEquilibrium problem(k.manipulator, k.pose, k.load);
    const Eigen::Matrix3d C_ref = analyze_inverse_point(problem, k.y).compliance;
    EXPECT_LT((C - C_ref).lpNorm<Eigen::Infinity>(), 1e-7 * C_ref.lpNorm<Eigen::Infinity>())
        << "axial " << axial << "\n" << C << "\n\n" << C_ref;
  }
}

// Central differences, h = 1e-6 in wrenches of ~1 N: the shot quantities are
// O(0.1..1) with O(1..10) second derivatives, so truncation ~1e-11 and
// round-off ~1e-10; 1e-6 leaves a wide margin below entries of ~1e-2..1.
TEST(WrenchChart, JacobiansMatchCentralDifferences) {
  for (bool axial : {false, true}) {
    const Known k = known_equilibrium(axial);
    const WrenchChart chart(k.manipulator, k.pose, k.load);
    ChartPoint p = chart.make_point();
    ChartWrenches z = chart.wrenches_of(k.y);
    z += (ChartWrenches() << 0.3, -0.2, 0.05, -0.1, 0.4, -0.03).finished();  // off the solution set
    ASSERT_TRUE(chart.shoot(z, true, &p));
    const auto shot = [&](const VectorXd& zz) {
      ChartPoint q = chart.make_point();
      chart.shoot(zz, false, &q);
      VectorXd out(9);
      out << q.offsets, q.inputs(0), q.inputs(2), q.inputs(4), q.inputs(1), q.inputs(3), q.inputs(5);
      return out;
    };
    const Eigen::MatrixXd D = testing_support::central_difference(shot, VectorXd(z), 1e-6);
    Eigen::MatrixXd J(9, 6);
    J << p.J_offsets_z, p.J_along_z, p.J_psi_z;
    EXPECT_LT((D - J).lpNorm<Eigen::Infinity>(), 1e-6) << "axial " << axial << "\n" << D - J;
    // dy/dz: the inverse unknowns the chart hands on, entries O(1e-2..10).
    const auto unknowns = [&](const VectorXd& zz) {
      ChartPoint q = chart.make_point();
      chart.shoot(zz, false, &q);
      return chart.inverse_unknowns(zz, q);
    };
    const Eigen::MatrixXd Dy = testing_support::central_difference(unknowns, VectorXd(z), 1e-6);
    EXPECT_LT((Dy - chart.inverse_unknowns_jacobian(p)).lpNorm<Eigen::Infinity>(), 1e-6) << "axial " << axial;
  }
}

// Every sample is an exact equilibrium of the inverse problem within the
// limits with the chart's compliance, and the sampling reaches the known
// equilibrium's region: some sample within one step of its inputs.
TEST(RedundancySampling, SamplesAreEquilibriaAndCoverAKnownOne) {
  const Known k = known_equilibrium(false);
  RedundancySamplingOptions options;
  const RedundancySampling s = sample_redundancy(k.manipulator, k.pose, k.load, options);
  ASSERT_GT(s.samples.size(), 10u);
  InverseEquilibrium problem(k.manipulator, k.pose, k.load);
  ForwardData data = problem.make_data();
  VectorXd c(problem.layout().num_constraints());
  int positive = 0;
  double nearest = 1e9;
  const double L = k.manipulator->characteristic_length;
  for (const RedundancySample& r : s.samples) {
    ASSERT_TRUE(problem.evaluate(r.y, &c, nullptr, data));
    EXPECT_LT(c.lpNorm<Eigen::Infinity>(), 1e-8);
    check_inputs(k.manipulator->model, r.y.head<6>());  // throws outside the limits
    positive += r.stiffness.has_value();
    const Inputs d = r.y.head<6>() - k.inputs;
    double distance = 0;
    for (int j = 0; j < 3; ++j) distance = std::max({distance, std::abs(d(2 * j)) / L, std::abs(d(2 * j + 1))});
    nearest = std::min(nearest, distance);
  }
  EXPECT_GT(positive, 5);
  EXPECT_LE(nearest, options.step);
  // Spot checks of the chart's compliance against the analysis, at samples
  // across the set (the tolerance of ComplianceMatchesTheAnalysis).
  for (size_t i = 0; i < s.samples.size(); i += std::max<size_t>(1, s.samples.size() / 5)) {
    const EquilibriumAnalysis a = analyze_inverse_point(problem, s.samples[i].y);
    EXPECT_LT((a.compliance - s.samples[i].compliance).lpNorm<Eigen::Infinity>(),
              1e-6 * a.compliance.lpNorm<Eigen::Infinity>()) << i;
  }
}

}  // namespace
