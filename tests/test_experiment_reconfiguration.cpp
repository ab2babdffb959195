// The reconfiguration experiment in its small configuration: its physics claims.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "experiments.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/modes.hpp"

using namespace ppcm;
using namespace ppcm::experiments;

namespace {

const CsvTable& table_named(const ExperimentOutcome& o, const std::string& name) {
  for (const CsvTable& t : o.tables)
    if (t.name() == name) return t;
  throw std::runtime_error("no table " + name);
}

Inputs inputs_of(const CsvTable& t, std::size_t i) {
  Inputs u;
  u << t.number(i, "q1_m"), t.number(i, "psi1_rad"), t.number(i, "q2_m"), t.number(i, "psi2_rad"),
      t.number(i, "q3_m"), t.number(i, "psi3_rad");
  return u;
}

Pose pose_of(const CsvTable& t, std::size_t i) {
  return Pose(t.number(i, "x_m"), t.number(i, "y_m"), t.number(i, "phi_rad"));
}

std::array<int, 3> bending_of(const CsvTable& t, std::size_t i) {
  return {int(std::get<long long>(t.at(i, "bending1"))), int(std::get<long long>(t.at(i, "bending2"))),
          int(std::get<long long>(t.at(i, "bending3")))};
}

// One run shared by the tests (the planner takes a second or two at n = 10).
const ExperimentOutcome& quick_run() {
  static const ExperimentOutcome outcome = [] {
    ExperimentConfig c;
    c.model = default_model();
    c.model.discretization.segments = 10;
    c.out = std::filesystem::temp_directory_path() / "ppcm_test_reconfiguration";
    c.quick = true;
    Progress silent(nullptr, false);
    c.progress = &silent;
    return run_reconfiguration(c);
  }();
  return outcome;
}

Model quick_model() {
  Model m = default_model();
  m.discretization.segments = 10;
  return m;
}

}  // namespace

TEST(ExperimentReconfiguration, PlansFourStepsAndEveryClaimHolds) {
  const ExperimentOutcome& o = quick_run();
  ASSERT_TRUE(o.ran) << o.message;
  EXPECT_EQ(o.summary["complete"], true) << o.message;
  for (const Claim& c : o.claims) EXPECT_TRUE(c.holds) << c.statement << ": " << c.numbers;
  EXPECT_EQ(o.table_lines.size(), 4u);
}

TEST(ExperimentReconfiguration, EveryPathPointIsWithinTheLimitsAndStable) {
  const ExperimentOutcome& o = quick_run();
  ASSERT_TRUE(o.ran) << o.message;
  const CsvTable& p = table_named(o, "reconfiguration_path");
  ASSERT_GT(p.rows(), 20u);
  const Model model = quick_model();
  for (std::size_t i = 0; i < p.rows(); ++i) {
    // The limits exactly, no margin: the plan must keep to them.
    EXPECT_TRUE(inputs_within_limits(model, inputs_of(p, i))) << "row " << i;
    EXPECT_EQ(std::get<long long>(p.at(i, "stable")), 1) << "row " << i;
    EXPECT_GT(p.number(i, "stability_margin_Nm_per_rad"), 0.0) << "row " << i;
  }
}

TEST(ExperimentReconfiguration, PointsReSolvedIndependentlyAreStableEquilibriaAtTheirPose) {
  const ExperimentOutcome& o = quick_run();
  ASSERT_TRUE(o.ran) << o.message;
  const CsvTable& p = table_named(o, "reconfiguration_path");
  const Model model = quick_model();
  // Every 12th point and the last: find_modes at the row's inputs (a search
  // of its own, started also from beam-theory shapes at the row's pose) must
  // find a stable equilibrium at that pose with that bending. 1e-7 in the
  // pose: both solves converge to |r| <= 1e-10, which fixes the pose to far
  // better than that; distinct equilibria at one input set differ by
  // millimetres or more.
  int checked = 0;
  for (std::size_t i = 0; i < p.rows(); i += (i + 12 < p.rows() || i + 1 == p.rows()) ? 12 : p.rows() - 1 - i) {
    ModesOptions opt;
    opt.guess_poses = {pose_of(p, i)};
    opt.max_rounds = 1;
    const ModesResult r = find_modes(model, inputs_of(p, i), Wrench::Zero(), opt);
    bool found = false;
    for (const ForwardResult& e : r.modes)
      if (e.analysis.stable && (e.shape->pose - pose_of(p, i)).lpNorm<Eigen::Infinity>() <= 1e-7 &&
          e.shape->bending == bending_of(p, i))
        found = true;
    EXPECT_TRUE(found) << "row " << i << ": " << r.message;
    ++checked;
    if (i + 1 == p.rows()) break;
  }
  EXPECT_GE(checked, 5);
}

TEST(ExperimentReconfiguration, EachStepEndsInTheAskedOrderBendingAndRotation) {
  const ExperimentOutcome& o = quick_run();
  ASSERT_TRUE(o.ran) << o.message;
  const CsvTable& p = table_named(o, "reconfiguration_path");
  std::array<int, 3> B{};
  for (int j = 0; j < 3; ++j) B[j] = o.summary["bending_B"][j].get<int>();
  std::array<int, 3> B2 = B;
  B2[1] = -B2[1];
  const std::array<std::string, 4> orders{"3-1-2", "1-2-3", "1-2-3", "2-3-1"};
  const std::array<std::array<int, 3>, 4> bendings{B, B, B2, B2};
  std::array<long, 4> last{-1, -1, -1, -1};
  for (std::size_t i = 0; i < p.rows(); ++i) last[std::get<long long>(p.at(i, "step")) - 1] = long(i);
  for (int s = 0; s < 4; ++s) {
    ASSERT_GE(last[s], 0) << "step " << s + 1 << " has no points";
    EXPECT_EQ(std::get<std::string>(p.at(last[s], "limb_order")), orders[s]) << "step " << s + 1;
    EXPECT_EQ(bending_of(p, last[s]), bendings[s]) << "step " << s + 1;
  }
  // The rotations: at least 0.4 rad each way (the brief's "large"); phi = 0
  // at steps 2 and 3 to the corrector tolerance (1e-8 is the round trip's).
  EXPECT_LE(p.number(last[0], "phi_rad"), -0.4 + 1e-9);
  EXPECT_NEAR(p.number(last[1], "phi_rad"), 0.0, 1e-8);
  EXPECT_NEAR(p.number(last[2], "phi_rad"), 0.0, 1e-8);
  EXPECT_GE(p.number(last[3], "phi_rad"), 0.4 - 1e-9);
}

TEST(ExperimentReconfiguration, PathIsContinuousAndOrderChangesOnlyWhereTwoDrivesCross) {
  const ExperimentOutcome& o = quick_run();
  ASSERT_TRUE(o.ran) << o.message;
  const CsvTable& p = table_named(o, "reconfiguration_path");
  const double L = quick_model().strips[0].length;
  for (std::size_t i = 1; i < p.rows(); ++i) {
    const Inputs a = inputs_of(p, i - 1), b = inputs_of(p, i);
    // Continuation steps are at most 1/50 of a segment's arclength (a few
    // hundredths); a snap would move the inputs' response, the pose, by
    // centimetres or tenths of a radian at once: 0.1 and 0.05 lie between.
    EXPECT_LT((scaled_inputs(a, L) - scaled_inputs(b, L)).norm(), 0.1) << "rows " << i - 1 << ", " << i;
    EXPECT_LT((pose_of(p, i) - pose_of(p, i - 1)).lpNorm<Eigen::Infinity>(), 0.05) << "rows " << i - 1 << ", " << i;
    if (std::get<std::string>(p.at(i, "limb_order")) != std::get<std::string>(p.at(i - 1, "limb_order"))) {
      bool crossed = false;
      for (int x = 0; x < 3; ++x)
        for (int y = x + 1; y < 3; ++y)
          if ((a(2 * x) - a(2 * y)) * (b(2 * x) - b(2 * y)) <= 0.0) crossed = true;
      EXPECT_TRUE(crossed) << "rows " << i - 1 << ", " << i;
    }
  }
}
