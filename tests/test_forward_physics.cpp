// The forward equilibrium against analytic values, symmetry and finite
// differences of whole solves.
#include <cmath>

#include <gtest/gtest.h>

#include "test_equilibria.hpp"

#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm {
namespace {

using test::make_inputs;

Model model_with(int segments, bool axial = false) {
  Model m = default_model();
  m.discretization = {segments, axial};
  return m;
}

const Inputs kHome = make_inputs({-0.04, 0, 0, 0, 0.04, 0});
// Bent configurations away from the straight singularity, loaded.
struct Case {
  Inputs u;
  Wrench load;
};
const std::vector<Case> kBent = {
    {make_inputs({-0.06, 0.3, 0.0, 0.1, 0.05, -0.2}), Wrench(1, -2, 0.05)},
    {make_inputs({-0.10, 0.5, -0.01, 0.2, 0.07, 0.1}), Wrench(0, 0, 0)},
    {make_inputs({-0.03, -0.2, 0.02, -0.4, 0.09, -0.3}), Wrench(-0.5, 1.0, -0.02)},
};

ForwardResult solve(const Model& m, const Inputs& u, const Wrench& w, const std::string& solver = "newton") {
  ForwardSolveOptions o;
  o.solver = solver;
  return solve_forward(m, u, w, o);
}

TEST(ForwardPhysics, HomeIsStraightWithTheFixedGuidedLateralStiffness) {
  // K_xx = 3 * 12 EI / L^3 for three straight fixed-guided strips (docs/model.md §15).
  const double EI = StripProperties().bending_stiffness(), L = 0.25;
  const double kxx = 3 * 12 * EI / (L * L * L);
  double previous_error = 0;
  for (int n : {20, 40, 80}) {
    const ForwardResult r = solve(model_with(n), kHome, Wrench::Zero());
    ASSERT_TRUE(r.report.converged()) << r.report.message;
    const ForwardLayout lay{model_with(n).passive_joints_per_limb()};
    EXPECT_NEAR(r.state(lay.pose() + 0), 0.0, 1e-12);
    EXPECT_NEAR(r.state(lay.pose() + 1), L, 1e-12);
    EXPECT_NEAR(r.state(lay.pose() + 2), 0.0, 1e-12);
    // Straight inextensible strips hold y and phi rigidly: C singular there,
    // K undefined, and the axial forces are not determined.
    EXPECT_FALSE(r.analysis.stiffness.has_value());
    EXPECT_FALSE(r.analysis.wrenches_unique);
    EXPECT_TRUE(r.analysis.stable);
    EXPECT_NEAR(r.analysis.compliance(1, 1), 0.0, 1e-15);
    EXPECT_NEAR(r.analysis.compliance(2, 2), 0.0, 1e-15);
    const double error = std::abs(1.0 / r.analysis.compliance(0, 0) - kxx) / kxx;
    // The discretisation error is O(1/n^2): 0.3 % at n = 20, and it quarters.
    EXPECT_LT(error, 0.3 * 400.0 / (n * n) / 100.0 * 1.2) << "n " << n;
    if (previous_error > 0) {
      EXPECT_NEAR(previous_error / error, 4.0, 0.2) << "n " << n;
    }
    previous_error = error;
  }
}

TEST(ForwardPhysics, AxialComplianceMakesHomeStiffnessFinite) {
  const ForwardResult r = solve(model_with(20, true), kHome, Wrench::Zero());
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  ASSERT_TRUE(r.analysis.stiffness.has_value());
  // Three parallel axial springs EA/L along y.
  const StripProperties s;
  EXPECT_NEAR((*r.analysis.stiffness)(1, 1), 3 * s.axial_stiffness() / s.length, 1e-6 * 3 * s.axial_stiffness() / s.length);
}

TEST(ForwardPhysics, StiffnessIsSymmetricAndMatchesFiniteDifferencesOfSolves) {
  const Model m = model_with(20);
  for (const Case& c : kBent) {
    const ForwardResult r = solve(m, c.u, c.load);
    ASSERT_TRUE(r.report.converged()) << r.report.message;
    ASSERT_TRUE(r.analysis.stiffness.has_value());
    const Eigen::Matrix3d K = *r.analysis.stiffness;
    EXPECT_LT((K - K.transpose()).norm(), 1e-9 * K.norm());
    EXPECT_LT((K * r.analysis.compliance - Eigen::Matrix3d::Identity()).norm(), 1e-8);
    // Central differences of whole solves, warm-started at the equilibrium.
    // Step 1e-4 N (N m): truncation ~h^2 times the third derivative, far
    // below the 1e-5 relative tolerance; round-off ~1e-14/1e-4.
    const ForwardLayout lay{m.passive_joints_per_limb()};
    auto backend = make_forward_backend("newton");
    Eigen::Matrix3d C_fd;
    for (int k = 0; k < 3; ++k) {
      const double h = 1e-4;
      Eigen::Vector3d pose[2];
      for (int s = 0; s < 2; ++s) {
        Wrench w = c.load;
        w(k) += s == 0 ? h : -h;
        ForwardEquilibrium p(m, c.u, w);
        Eigen::VectorXd x = r.state;
        ASSERT_TRUE(backend->solve(p, &x).converged());
        pose[s] = x.segment<3>(lay.pose());
      }
      C_fd.col(k) = (pose[0] - pose[1]) / (2 * h);
    }
    EXPECT_LT((C_fd - r.analysis.compliance).norm(), 1e-5 * r.analysis.compliance.norm())
        << "C analytic\n" << r.analysis.compliance << "\nC finite differences\n" << C_fd;
  }
}

TEST(ForwardPhysics, MirroredInputsGiveTheMirroredPose) {
  // x -> -x swaps limbs 1 and 3: (q, psi) of limb j -> (-q, -psi) of limb 4-j,
  // and the load (fx, fy, mz) -> (-fx, fy, -mz).
  const Model m = model_with(20);
  for (const Case& c : kBent) {
    Inputs mu;
    for (int j = 0; j < 3; ++j) {
      mu(2 * (2 - j)) = -c.u(2 * j);
      mu(2 * (2 - j) + 1) = -c.u(2 * j + 1);
    }
    const Wrench mw(-c.load(0), c.load(1), -c.load(2));
    const ForwardResult a = solve(m, c.u, c.load), b = solve(m, mu, mw);
    ASSERT_TRUE(a.report.converged() && b.report.converged());
    const ForwardLayout lay{m.passive_joints_per_limb()};
    const Eigen::Vector3d pa = a.state.segment<3>(lay.pose()), pb = b.state.segment<3>(lay.pose());
    // Both are converged to 1e-10 in residual; poses agree to round-off.
    EXPECT_NEAR(pb(0), -pa(0), 1e-10);
    EXPECT_NEAR(pb(1), pa(1), 1e-10);
    EXPECT_NEAR(pb(2), -pa(2), 1e-10);
    EXPECT_EQ(a.analysis.stable, b.analysis.stable);
  }
}

TEST(ForwardPhysics, UnreachableInputsAreReportedAsFailure) {
  // Rails extended to +-1 m and the outer drives 1.2 m apart: the two outer
  // strips (0.25 m each) cannot span 1.2 - 0.08 m between them.
  Model m = model_with(20);
  m.prismatic_limits = {-1.0, 1.0};
  // Refused before any solve (inputs_within_reach), with the pair and the
  // distances: strips 1 and 2 are 0.6 m apart, at most 0.25 + 0.25 (+1e-3
  // slack) + 0.04 m can span.
  const ForwardResult r = solve(m, make_inputs({-0.6, 0.0, 0.0, 0.0, 0.6, 0.0}), Wrench::Zero());
  EXPECT_EQ(r.report.status, SolveStatus::kInfeasible);
  EXPECT_EQ(r.report.iterations, 0);
  EXPECT_FALSE(r.has_equilibrium());
  EXPECT_NE(r.report.message.find("strips 1 and 2 are 0.6 m apart"), std::string::npos) << r.report.message;
  EXPECT_NE(r.report.message.find("0.5405 m"), std::string::npos) << r.report.message;
}

TEST(ForwardPhysics, ModeDescriptorsFollowTheInputs) {
  EXPECT_EQ(limb_order(make_inputs({-0.04, 0, 0, 0, 0.04, 0})), "1-2-3");
  EXPECT_EQ(limb_order(make_inputs({0.01, 0, 0.05, 0, -0.03, 0})), "3-1-2");
  // Middle drive moved past the third (crossed order) still solves.
  const ForwardResult r = solve(model_with(20), make_inputs({-0.04, 0, 0.06, 0, 0.03, 0}), Wrench::Zero());
  EXPECT_TRUE(r.report.converged()) << r.report.message;
}

}  // namespace
}  // namespace ppcm
