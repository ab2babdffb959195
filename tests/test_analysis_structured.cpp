// The O(n) equilibrium analysis (chain_hessian.hpp) against the dense
// reference at forward equilibria of the default model: every working mode
// (stable and unstable ones) at several inputs and loads, n = 10, 20, 40,
// inextensible and with axial compliance; and the straight home state
// (closures of rank 2), which it takes too.
#include <cmath>
#include <iostream>

#include <gtest/gtest.h>

#include "test_equilibria.hpp"

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/modes.hpp"
#include "ppcm/solvers/redundancy_sampling.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"

namespace ppcm {
namespace {

using test::make_inputs;

// Tolerances as in test_chain_hessian.cpp: compliance and stiffness 1e-8
// relative (1e-6 with axial springs, where the dense reference itself
// cancels EA/l against EI/l and is off by ~1e-8), the margin to 1e-8
// relative plus 1e-12 of the Hessian's scale k sqrt(n) (the structured
// margin is certified to 1e-10 |margin| + 1e-14 ||H_j||_F, the dense
// eigenvalues carry a few eps ||H||).
void expect_same(const ForwardEquilibrium& fwd, const Eigen::VectorXd& state, bool axial, int* structured,
                 int* unstable) {
  const EquilibriumAnalysis s = analyze_forward_state(fwd, state);
  const EquilibriumAnalysis d = analyze_forward_state(fwd, state, AnalysisMethod::kDense);
  const double tol = axial ? 1e-6 : 1e-8;
  const int n = fwd.manipulator()->model.discretization.segments;
  const double scale = fwd.manipulator()->chains[0].passive_stiffness.maxCoeff() * std::sqrt(double(n));
  EXPECT_EQ(s.stable, d.stable);
  EXPECT_EQ(s.platform_freedom, d.platform_freedom);
  EXPECT_EQ(s.wrenches_unique, d.wrenches_unique);
  EXPECT_NEAR(s.stability_margin, d.stability_margin, 1e-12 * scale + 1e-8 * std::abs(d.stability_margin));
  EXPECT_LE((s.compliance - d.compliance).norm(), tol * d.compliance.norm());
  EXPECT_EQ(s.has_compliance, d.has_compliance);
  // Where both are defined, C is K's inverse (1e-8: the tolerance above).
  if (s.stiffness && s.has_compliance)
    EXPECT_LE((*s.stiffness * s.compliance - Eigen::Matrix3d::Identity()).norm(), 1e-8);
  ASSERT_EQ(s.stiffness.has_value(), d.stiffness.has_value());
  if (s.stiffness) EXPECT_LE((*s.stiffness - *d.stiffness).norm(), tol * d.stiffness->norm());
  *structured += s.structured;
  *unstable += !d.stable;
}

TEST(StructuredAnalysis, EqualsTheDenseOneOnEveryModeOfTheDefaultModel) {
  int structured = 0, total = 0, unstable = 0;
  const Inputs inputs[] = {make_inputs({-0.04, -0.3, 0.0, 0.0, 0.04, 0.3}),
                           make_inputs({-0.06, 0.3, 0.0, 0.1, 0.05, -0.2})};
  const Wrench loads[] = {Wrench::Zero(), Wrench(1, -2, 0.05)};
  for (bool axial : {false, true}) {
    for (int n : {10, 20, 40}) {
      Model m = default_model();
      m.discretization = {n, axial};
      const auto manipulator = make_manipulator(m);
      for (const Inputs& u : inputs) {
        for (const Wrench& load : loads) {
          SCOPED_TRACE("n " + std::to_string(n) + (axial ? " axial" : "") + " load " + std::to_string(load(1)));
          const ModesResult r = find_modes(manipulator, u, load, ModesOptions{});
          if (!r.found()) continue;
          const ForwardEquilibrium fwd(manipulator, u, load);
          for (const ForwardResult& mode : r.modes) {
            expect_same(fwd, mode.state, axial, &structured, &unstable);
            ++total;
          }
        }
      }
    }
  }
  std::cout << "[structured analysis] " << structured << " of " << total << " equilibria structured, " << unstable
            << " unstable\n";
  EXPECT_GE(total, 20);
  EXPECT_GE(unstable, 5);               // saddles are covered
  EXPECT_GE(structured, total * 9 / 10);  // the fallback is rare on bent strips
}

// The straight home state (each limb's closure of rank 2) takes the O(n)
// path too and answers as the dense reference: at n = 600 the dense one
// took about 1 s and 0.2 GB per call, and every inverse from home asked it.
// The margin to 1e-9 relative (the structured one is certified to 1e-10
// |margin| + 1e-14 ||H||_F, here about 1e-12 relative; the dense one carries
// a few eps ||H||), C to 1e-8 relative (both solve the same well-posed
// Schur complement; cond ~ 1e3).
TEST(StructuredAnalysis, StraightHomeTakesTheStructuredPath) {
  const Model m = default_model();
  const StraightConfiguration home = straight_configuration(m);
  const ForwardEquilibrium fwd(m, home.inputs, Wrench::Zero());
  const Eigen::VectorXd x = fwd.straight_state(home.pose);
  const EquilibriumAnalysis s = analyze_forward_state(fwd, x);
  const EquilibriumAnalysis d = analyze_forward_state(fwd, x, AnalysisMethod::kDense);
  EXPECT_TRUE(s.structured);
  EXPECT_LT(s.platform_freedom, 3);
  EXPECT_EQ(s.platform_freedom, d.platform_freedom);
  EXPECT_FALSE(s.wrenches_unique);
  EXPECT_FALSE(d.wrenches_unique);
  EXPECT_TRUE(s.stable);
  EXPECT_EQ(s.stable, d.stable);
  EXPECT_NEAR(s.stability_margin, d.stability_margin, 1e-9 * std::abs(d.stability_margin));
  // Straight strips hold the platform rigidly along them: C is singular, and
  // still computed (its projection on the free platform motions).
  EXPECT_TRUE(s.has_compliance);
  EXPECT_LE((s.compliance - d.compliance).norm(), 1e-8 * d.compliance.norm());
  EXPECT_FALSE(s.stiffness.has_value());
}

// Every sample of the redundancy at (0, 0.2 m, 0), the redundancy
// experiment's pose and sampling (all working modes and limb orders, many
// near a fold): the O(n) analysis calls each stable or not as the dense
// reference does, wherever the dense margin is clear of round-off (1e-6 of
// the stiffness scale EI/L: a decision nearer zero is a coin toss for
// both), and agrees on the margin to 1e-6 of that scale.
TEST(StructuredAnalysis, AgreesWithTheDenseOneOnEverySampleOfAPose) {
  const Model model = default_model();
  const auto manipulator = make_manipulator(model);
  const Pose pose(0.0, 0.2, 0.0);
  RedundancySamplingOptions so;
  so.stressed_seeds = 0;
  const RedundancySampling s = sample_redundancy(manipulator, pose, Wrench::Zero(), so);
  ASSERT_GT(s.samples.size(), 1000u);
  const InverseEquilibrium problem(manipulator, pose, Wrench::Zero());
  const double scale = model.strips[0].bending_stiffness() / model.strips[0].length;  // EI/L
  int compared = 0, disagree = 0, structured = 0, near_zero = 0;
  double worst = 0;
  for (const RedundancySample& r : s.samples) {
    const ForwardEquilibrium fp = problem.forward_at(problem.inputs_of(r.y));
    const Eigen::VectorXd x = problem.forward_state_of(r.y);
    const EquilibriumAnalysis fast = analyze_forward_state(fp, x, AnalysisMethod::kAutomatic);
    const EquilibriumAnalysis dense = analyze_forward_state(fp, x, AnalysisMethod::kDense);
    structured += fast.structured;
    if (std::abs(dense.stability_margin) < 1e-6 * scale) {
      ++near_zero;
      continue;
    }
    ++compared;
    disagree += fast.stable != dense.stable;
    worst = std::max(worst, std::abs(fast.stability_margin - dense.stability_margin) / scale);
  }
  std::cout << compared << " compared, " << near_zero << " near zero, " << structured << " by the O(n) path, "
            << disagree << " disagree, worst margin difference " << worst << " EI/L\n";
  EXPECT_GT(structured, compared / 2);  // the O(n) path is what is being tested
  EXPECT_EQ(disagree, 0);
  EXPECT_LE(worst, 1e-6);
}

}  // namespace
}  // namespace ppcm
