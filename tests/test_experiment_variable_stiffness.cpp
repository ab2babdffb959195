// The variable-stiffness experiment in its small configuration (n = 10, a
// thinner sampling): the stiffness ratio at the pose, the range against the
// max-stiffness inverse, and every extreme checked by a forward solve.
#include <cmath>
#include <filesystem>
#include <map>

#include <gtest/gtest.h>

#include "experiments.hpp"
#include "ppcm/core/model.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/modes.hpp"
#include "ppcm/solvers/registry.hpp"

namespace {

using namespace ppcm;
using namespace ppcm::experiments;

TEST(VariableStiffnessExperiment, RatioRangeAndExtremesRoundTrip) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the range's polish (PPCM_WITH_IPOPT=OFF)";
  Progress silent(nullptr, false);
  ExperimentConfig config;
  config.model = default_model();
  config.model.discretization.segments = 10;
  config.out = std::filesystem::temp_directory_path() / "ppcm_test_variable_stiffness";
  config.quick = true;
  config.jobs = 2;
  config.progress = &silent;
  const ExperimentOutcome o = run_variable_stiffness(config);
  ASSERT_TRUE(o.ran) << o.message;
  const CsvTable& t = o.tables.at(0);
  const Pose pose(0.0, 0.2, 0.0);
  const ForwardLayout FL{config.model.passive_joints_per_limb()};

  std::map<std::string, double> along;  // kind -> its stiffness along its direction
  int samples = 0;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const std::string kind = std::get<std::string>(t.at(r, "kind"));
    // Every row is a stable equilibrium by the analysis.
    EXPECT_GT(t.number(r, "stability_margin_Nm_per_rad"), 0.0) << kind << " row " << r;
    if (kind == "sample") {
      ++samples;
      continue;
    }
    const bool y = kind.back() == 'y';
    along[kind] = t.number(r, y ? "stiffness_y_N_per_m" : "stiffness_x_N_per_m");
    // Independently: a forward solve at the row's inputs finds a stable
    // equilibrium at the pose to 1e-8 (the round-trip tolerance of
    // stiffness_range and solve_inverse) with the stiffness reported (1e-6
    // relative: two converged solves of one equilibrium). From a guess at
    // the pose first; where that lands in another working mode of the same
    // inputs (they hold several), the stable mode with the row's bending.
    Inputs u;
    const char* cols[6] = {"q1_m", "psi1_rad", "q2_m", "psi2_rad", "q3_m", "psi3_rad"};
    for (int i = 0; i < 6; ++i) u(i) = t.number(r, cols[i]);
    auto at_pose = [&](const ForwardResult& f) {
      return f.report.converged() && (f.state.segment<3>(FL.pose()) - pose).lpNorm<Eigen::Infinity>() <= 1e-8;
    };
    ForwardSolveOptions opt;
    opt.guess_pose = pose;
    ForwardResult f = solve_forward(config.model, u, Wrench::Zero(), opt);
    if (!at_pose(f)) {
      const std::string b = std::get<std::string>(t.at(r, "bending"));
      ASSERT_EQ(b.size(), 3u);
      std::array<int, 3> signs{};
      for (int j = 0; j < 3; ++j) signs[j] = b[j] == '+' ? 1 : -1;
      f = solve_forward_with_bending(make_manipulator(config.model), u, Wrench::Zero(), signs, ForwardSolveOptions{});
    }
    ASSERT_TRUE(at_pose(f)) << kind << ": " << f.report.message;
    EXPECT_TRUE(f.analysis.stable) << kind;
    const double c = y ? f.analysis.compliance(1, 1) : f.analysis.compliance(0, 0);
    EXPECT_NEAR(1.0 / c, along[kind], 1e-6 * along[kind]) << kind;
    EXPECT_LE(t.number(r, "pose_error_m"), 1e-8) << kind;
  }
  EXPECT_GE(samples, 10);
  ASSERT_EQ(along.size(), 5u);  // least/greatest along x and y, the inverse
  // Variable stiffness at a fixed pose: a factor of at least 10 along x and
  // along y (at n = 10 they are ~60 and ~10: see the experiment's summary).
  EXPECT_GE(along["greatest_x"] / along["least_x"], 10.0);
  EXPECT_GE(along["greatest_y"] / along["least_y"], 10.0);
  // The range's greatest along x is at least the max-stiffness inverse's
  // (1e-6 relative: the stationarity tolerances of two polished optima).
  EXPECT_GE(along["greatest_x"], (1 - 1e-6) * along["max_stiffness_inverse_x"]);
  // Every sample lies within the range's bounds (the least is the least
  // stable sample; the greatest is refined beyond the samples).
  for (std::size_t r = 0; r < t.rows(); ++r) {
    if (std::get<std::string>(t.at(r, "kind")) != "sample") continue;
    EXPECT_GE(t.number(r, "stiffness_x_N_per_m"), along["least_x"] * (1 - 1e-6));
    EXPECT_LE(t.number(r, "stiffness_x_N_per_m"), along["greatest_x"] * (1 + 1e-6));
    EXPECT_GE(t.number(r, "stiffness_y_N_per_m"), along["least_y"] * (1 - 1e-6));
    EXPECT_LE(t.number(r, "stiffness_y_N_per_m"), along["greatest_y"] * (1 + 1e-6));
  }
  for (const Claim& c : o.claims) EXPECT_TRUE(c.holds) << c.statement << ": " << c.numbers;
}

}  // namespace
