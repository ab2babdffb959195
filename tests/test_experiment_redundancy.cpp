// The redundancy experiment in its small configuration (n = 10): three
// stable input sets that hold one pose, with the stiffness ordering they are
// picked for, and their strip shapes consistent with their inputs.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "experiment_config.hpp"

#include "experiments.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/core/model.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "redundancy_sets.hpp"

namespace {

using namespace ppcm;
using namespace ppcm::experiments;

Inputs inputs_of_row(const CsvTable& t, std::size_t r) {
  Inputs u;
  const char* names[6] = {"q1_m", "psi1_rad", "q2_m", "psi2_rad", "q3_m", "psi3_rad"};
  for (int i = 0; i < 6; ++i) u(i) = t.number(r, names[i]);
  return u;
}

TEST(RedundancyExperiment, ThreeStableSetsHoldOnePoseWithTheirStiffnessOrdering) {
  Progress silent(nullptr, false);
  ExperimentConfig config = quick_config("redundancy");
  config.progress = &silent;
  const ExperimentOutcome o = run_redundancy(config);
  ASSERT_TRUE(o.ran) << o.message;
  ASSERT_EQ(o.tables.size(), 2u);
  const CsvTable& sets = o.tables[0];
  ASSERT_EQ(sets.rows(), 3u);
  const Pose pose = redundancy_pose();

  for (std::size_t r = 0; r < 3; ++r) {
    // The round trip's pose: the inverse problem's pose tolerance (1e-8 m,
    // rad) is what the sets are required to share.
    EXPECT_NEAR(sets.number(r, "x_m"), pose(0), 1e-8) << "set " << r + 1;
    EXPECT_NEAR(sets.number(r, "y_m"), pose(1), 1e-8) << "set " << r + 1;
    EXPECT_NEAR(sets.number(r, "phi_rad"), pose(2), 1e-8) << "set " << r + 1;
    EXPECT_EQ(sets.number(r, "stable"), 1.0);
    EXPECT_GT(sets.number(r, "stability_margin_Nm_per_rad"), 0.0);
    const Inputs u = inputs_of_row(sets, r);
    EXPECT_NO_THROW(check_inputs(config.model, u));
    EXPECT_EQ(std::get<std::string>(sets.at(r, "limb_order")), limb_order(u));
    // The stiffness along an axis is 1 / C_ii, in the table both ways.
    EXPECT_NEAR(sets.number(r, "stiffness_x_N_per_m") * sets.number(r, "C_xx_m_per_N"), 1.0, 1e-12);

    // Independent round trip: a fresh forward solve at the set's inputs from
    // a guess of the pose only (not the set's state) finds the same
    // equilibrium: the pose to 1e-8 and the same stiffness to 1e-6 relative
    // (Newton to 1e-10 in the residual; the stiffness is its derivative).
    ForwardSolveOptions opt;
    opt.guess_pose = pose;
    const ForwardResult f = solve_forward(config.model, u, Wrench::Zero(), opt);
    ASSERT_TRUE(f.report.converged()) << "set " << r + 1 << ": " << f.report.message;
    EXPECT_LT((f.shape->pose - pose).lpNorm<Eigen::Infinity>(), 1e-8) << "set " << r + 1;
    ASSERT_TRUE(f.analysis.stiffness);
    EXPECT_NEAR(f.analysis.stiffness->coeff(0, 0), sets.number(r, "K_xx_N_per_m"),
                1e-6 * std::abs(sets.number(r, "K_xx_N_per_m")));
    EXPECT_NEAR(f.analysis.stiffness->coeff(1, 1), sets.number(r, "K_yy_N_per_m"),
                1e-6 * std::abs(sets.number(r, "K_yy_N_per_m")));
  }

  // What the sets are picked for: set 1 stiffest along x and y, set 2 the
  // softest along y and softer than set 1 along x, set 3 stiffer than set 2
  // along y and softer than set 1 along x. And the redundancy matters: over
  // a factor 5 between sets 1 and 2 along each axis (26 along x
  // and 6.3 along y at n = 20).
  const auto kx = [&](int s) { return sets.number(s - 1, "stiffness_x_N_per_m"); };
  const auto ky = [&](int s) { return sets.number(s - 1, "stiffness_y_N_per_m"); };
  EXPECT_GT(kx(1), kx(2));
  EXPECT_GT(kx(1), kx(3));
  EXPECT_GT(ky(1), ky(2));
  EXPECT_GT(ky(3), ky(2));
  EXPECT_GT(kx(1), 5 * kx(2));
  EXPECT_GT(ky(1), 5 * ky(2));
  for (const Claim& c : o.claims) EXPECT_TRUE(c.holds) << c.statement << ": " << c.numbers;

  // The shapes: each strip starts at its base on the rail, (q_j, 0) on the
  // default model's rails, and ends at its clamp on the platform, the
  // attachment a_j placed by the pose (phi = 0: pose + a_j), to the
  // closure's tolerance.
  const CsvTable& shapes = o.tables[1];
  for (std::size_t r = 0; r < 3; ++r) {
    const Inputs u = inputs_of_row(sets, r);
    for (int j = 0; j < 3; ++j) {
      double bx = NAN, by = NAN, tx = NAN, ty = NAN;
      int last = -1;
      for (std::size_t i = 0; i < shapes.rows(); ++i) {
        if (shapes.number(i, "set_index") != double(r + 1) || shapes.number(i, "strip") != double(j + 1)) continue;
        const int p = int(shapes.number(i, "point"));
        if (p == 0) bx = shapes.number(i, "x_m"), by = shapes.number(i, "y_m");
        if (p > last) last = p, tx = shapes.number(i, "x_m"), ty = shapes.number(i, "y_m");
      }
      EXPECT_NEAR(bx, u(2 * j), 1e-12);
      EXPECT_NEAR(by, 0.0, 1e-12);
      const Eigen::Vector2d a = config.model.attachments[j];
      EXPECT_NEAR(tx, pose(0) + a(0), 1e-8) << "set " << r + 1 << " strip " << j + 1;
      EXPECT_NEAR(ty, pose(1) + a(1), 1e-8) << "set " << r + 1 << " strip " << j + 1;
    }
  }
}

}  // namespace
