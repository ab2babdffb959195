// The solvers experiment in its small configuration (n = 10, 12 seeded
// inputs for the Newton backends, 6 for ceres, ipopt and nlopt, 3 for
// ceres-numeric and nlopt-auglag): success, and agreement with newton.
#include <cmath>
#include <filesystem>
#include <map>

#include <gtest/gtest.h>

#include "experiments.hpp"
#include "ppcm/core/model.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/registry.hpp"

namespace {

using namespace ppcm;
using namespace ppcm::experiments;

TEST(SolversExperiment, EveryBackendSucceedsAndAgreesWithNewton) {
  Progress silent(nullptr, false);
  ExperimentConfig config;
  config.model = default_model();
  config.model.discretization.segments = 10;
  config.out = std::filesystem::temp_directory_path() / "ppcm_test_solvers";
  config.quick = true;
  config.jobs = 2;  // the thread-safe backends in parallel, ipopt on one thread
  config.progress = &silent;
  const ExperimentOutcome o = run_solvers(config);
  ASSERT_TRUE(o.ran) << o.message;
  const CsvTable& per_backend = o.tables[0];
  const CsvTable& runs = o.tables[1];
  // Every backend of the registry, newton first (the reference).
  ASSERT_EQ(per_backend.rows(), forward_backend_names().size());
  EXPECT_EQ(std::get<std::string>(per_backend.at(0, "backend")), "newton");

  for (std::size_t r = 0; r < per_backend.rows(); ++r) {
    const std::string name = std::get<std::string>(per_backend.at(r, "backend"));
    // The README's study (the same seeded inputs, n = 20) has every backend
    // above 99.7 %: on these few inputs each converges on all of them.
    EXPECT_EQ(per_backend.number(r, "success_rate"), 1.0) << name;
    // Where a backend reaches newton's equilibrium the poses agree to 1e-8
    // for the backends that stop at |r|_inf <= 1e-10, to 1e-6 for NLopt's
    // (1e-8: its floors). The full run measured at most 8.7e-11 and 3.7e-7.
    const double same = per_backend.number(r, "same_equilibrium");
    EXPECT_GE(same, 1) << name;
    const double tolerance = forward_backend(name).defaults.residual_tolerance <= 1e-10 ? 1e-8 : 1e-6;
    EXPECT_EQ(per_backend.number(r, "agreement_tolerance_m"), tolerance) << name;
    EXPECT_LE(per_backend.number(r, "max_pose_difference_same_m"), tolerance) << name;
    if (name == "ipopt") {
      EXPECT_EQ(per_backend.number(r, "threads"), 1);  // MUMPS is not thread-safe
    }
    EXPECT_GT(per_backend.number(r, "median_time_s"), 0.0) << name;
  }
  EXPECT_EQ(per_backend.number(0, "time_ratio_to_newton"), 1.0);

  // Independently of the experiment's bookkeeping: a fresh newton solve from
  // straight at a sample's inputs gives the pose the table reports (the
  // solve is deterministic: 1e-12), and where ceres and newton-dense both
  // report newton's equilibrium their poses agree with each other to 1e-8.
  const Model& model = config.model;
  const ForwardLayout FL{model.passive_joints_per_limb()};
  std::map<std::pair<std::string, long long>, Pose> pose_of;
  std::map<std::pair<std::string, long long>, bool> same_of;
  for (std::size_t r = 0; r < runs.rows(); ++r) {
    if (runs.number(r, "converged") != 1) continue;
    const auto key = std::make_pair(std::get<std::string>(runs.at(r, "backend")), std::get<long long>(runs.at(r, "sample")));
    pose_of[key] = Pose(runs.number(r, "pose_x_m"), runs.number(r, "pose_y_m"), runs.number(r, "pose_phi_rad"));
    same_of[key] = std::holds_alternative<long long>(runs.at(r, "same_equilibrium")) &&
                   std::get<long long>(runs.at(r, "same_equilibrium")) == 1;
    if (key.first != "newton" || key.second >= 3) continue;
    Inputs u;
    const char* cols[6] = {"q1_m", "psi1_rad", "q2_m", "psi2_rad", "q3_m", "psi3_rad"};
    for (int i = 0; i < 6; ++i) u(i) = runs.number(r, cols[i]);
    const ForwardResult f = solve_forward(model, u, Wrench::Zero(), ForwardSolveOptions{});
    ASSERT_TRUE(f.report.converged()) << f.report.message;
    EXPECT_LE((f.state.segment<3>(FL.pose()) - pose_of[key]).lpNorm<Eigen::Infinity>(), 1e-12);
  }
  int compared = 0;
  for (const auto& [key, pose] : pose_of) {
    if (key.first != "ceres" || !same_of[key]) continue;
    const auto dense = std::make_pair(std::string("newton-dense"), key.second);
    if (!pose_of.count(dense) || !same_of[dense]) continue;
    EXPECT_LE((pose - pose_of[dense]).lpNorm<Eigen::Infinity>(), 1e-8) << "sample " << key.second;
    ++compared;
  }
  if (has_forward_backend("ceres")) {
    EXPECT_GE(compared, 5);
  }
  // The claims: newton converges everywhere, the same equilibria agree to 1e-8.
  ASSERT_GE(o.claims.size(), 2u);
  EXPECT_TRUE(o.claims[0].holds) << o.claims[0].numbers;
  EXPECT_TRUE(o.claims[1].holds) << o.claims[1].numbers;
}

}  // namespace
