// The global search of the stiffness objectives (solvers/drive/
// global_search.hpp), the attainable range (stiffness_range.hpp), the cache
// of samplings and the tracking along poses, each judged independently:
// relative stiffness errors from the forward round trip's own analysis,
// other solvers' optima, and the stability the analysis reports.
#include <cmath>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/inverse_objectives.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/global_search.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/inverse_tracking.hpp"
#include "ppcm/solvers/redundancy_sampling.hpp"
#include "ppcm/solvers/registry.hpp"
#include "ppcm/solvers/stiffness_range.hpp"
#include "ppcm/solvers/stiffness_targets.hpp"

namespace {

using namespace ppcm;

// The answer's own round trip: stable, at the pose to 1e-8, and its
// stiffness within 1 % of the target in every principal direction.
void expect_meets(const InverseResult& r, const AttainableTarget& t) {
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  const ForwardResult& e = r.equilibrium;
  ASSERT_TRUE(e.report.converged() && e.analysis.stable && e.analysis.stiffness);
  EXPECT_LE(r.pose_error.lpNorm<Eigen::Infinity>(), 1e-8);
  EXPECT_LE(stiffness_mismatch(*e.analysis.stiffness, t.stiffness).largest(), 0.01);
  check_inputs(default_model(), r.inputs);  // throws outside the limits
}

// Local ipopt misses most of these targets (the README's study); the global
// search must meet each. Seed 7: three targets, ~1 s.
TEST(GlobalSearch, MeetsAttainableTargets) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Model model = default_model();
  int checked = 0;
  for (const AttainableTarget& t : attainable_targets(model, 3, 7)) {
    const auto objective = make_target_stiffness_objective(t.stiffness);
    InverseSolveOptions opt;
    opt.global.use_cache = false;
    const InverseResult r = solve_inverse(model, t.pose, t.load, *objective, opt);
    ASSERT_TRUE(r.global.has_value());
    expect_meets(r, t);
    ++checked;
  }
  EXPECT_EQ(checked, 3);
}

// A target whose hidden inputs sit near a prismatic limit (target 22 of
// seed 1 in the study: q3 3.2 mm inside -0.2 m). Its equilibrium is on a
// sheet of strongly self-stressed strips (tip forces ~45 N, kinked against
// each other) that lies within the limits only in a sliver ~2 cm thick
// along the face q3 = -0.2 m, and that the walk reaches from the rest of
// the set only through the outside of the limits: with the walks stopped
// 0.05 m past the limits (the old margin) the best answer was 98 % off;
// with 0.1 m (RedundancySamplingOptions::limit_margin) it is met. ~1 s.
TEST(GlobalSearch, MeetsATargetWhoseInputsSitNearAPrismaticLimit) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  Model model = default_model();
  const std::vector<AttainableTarget> targets = attainable_targets(model, 23, 1);
  const AttainableTarget& t = targets[22];
  // The premise (the generator's draw): 4 mm, not more, from the limit.
  double to_limit = INFINITY;
  for (int j = 0; j < kNumLimbs; ++j)
    to_limit = std::min({to_limit, t.inputs(2 * j) - model.prismatic_limits.min,
                         model.prismatic_limits.max - t.inputs(2 * j)});
  ASSERT_LT(to_limit, 0.004);
  const auto objective = make_target_stiffness_objective(t.stiffness);
  InverseSolveOptions opt;
  opt.global.use_cache = false;
  const InverseResult r = solve_inverse(model, t.pose, t.load, *objective, opt);
  ASSERT_TRUE(r.global.has_value());
  EXPECT_TRUE(r.global->met);
  expect_meets(r, t);
}

// Target 0 of the study's seed 1: strips 1 and 2 push against each other
// through the platform (tip forces near -60 and +80 EI/L^2, the third strip
// a few EI/L^2). No random wrench seed on the scale EI/L^2 reaches its sheet,
// nor a walk from one; a seed with a self-stress of that pair does
// (RedundancySamplingOptions::stressed_seeds). ~1 s.
TEST(GlobalSearch, MeetsATargetOfTwoStripsPushingAgainstEachOther) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Model model = default_model();
  const AttainableTarget t = attainable_targets(model, 1, 1)[0];
  const auto objective = make_target_stiffness_objective(t.stiffness);
  InverseSolveOptions opt;
  opt.global.use_cache = false;
  // The premise: without the stressed seeds the best answer is far off.
  opt.global.sampling.stressed_seeds = 0;
  const InverseResult without = solve_inverse(model, t.pose, t.load, *objective, opt);
  ASSERT_TRUE(without.global.has_value());
  EXPECT_FALSE(without.global->met);
  EXPECT_FALSE(without.report.converged());
  opt.global.sampling.stressed_seeds = RedundancySamplingOptions().stressed_seeds;
  ASSERT_GT(opt.global.sampling.stressed_seeds, 0);
  const InverseResult r = solve_inverse(model, t.pose, t.load, *objective, opt);
  ASSERT_TRUE(r.global.has_value());
  EXPECT_TRUE(r.global->met);
  expect_meets(r, t);
}

// The quick stage (GlobalSearchOptions::quick_nodes): target 3 of the
// study's seed 1 is met in the quick sampling, and that answer stands (the
// same checks as every answer); with the stage off it is met from the whole
// sampling, of which the quick one is the first moves. ~0.3 s.
TEST(GlobalSearch, ATargetMetInTheQuickSamplingIsAnsweredFromIt) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Model model = default_model();
  const AttainableTarget t = attainable_targets(model, 4, 1)[3];
  const auto objective = make_target_stiffness_objective(t.stiffness);
  InverseSolveOptions opt;
  opt.global.use_cache = false;
  ASSERT_GT(opt.global.quick_nodes, 0);
  const InverseResult quick = solve_inverse(model, t.pose, t.load, *objective, opt);
  ASSERT_TRUE(quick.global.has_value());
  EXPECT_TRUE(quick.global->quick);
  EXPECT_TRUE(quick.global->met);
  EXPECT_LE(quick.global->sampling->node_solves, opt.global.quick_nodes);
  expect_meets(quick, t);
  opt.global.quick_nodes = 0;
  const InverseResult whole = solve_inverse(model, t.pose, t.load, *objective, opt);
  ASSERT_TRUE(whole.global.has_value());
  EXPECT_FALSE(whole.global->quick);
  EXPECT_GT(whole.global->sampling->node_solves, 3 * quick.global->sampling->node_solves);
  EXPECT_GT(whole.global->sampling->samples.size(), quick.global->sampling->samples.size());
  expect_meets(whole, t);
}

// At n = 200 the sampling is made on the same strips in 40 segments
// (GlobalSearchOptions::sampling_segments) and its candidates are lifted
// onto the model's rails: attainable targets (the K of equilibria of the
// n = 200 model) are met, each answer an exact stable equilibrium of the
// n = 200 model (the round trip's own analysis), and the samples are of the
// coarse layout. ~0.2 s.
TEST(GlobalSearch, AFineModelIsSearchedOnACoarseSampling) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  Model model = default_model();
  model.discretization.segments = 200;
  InverseSolveOptions opt;
  opt.global.use_cache = false;
  ASSERT_EQ(opt.global.sampling_segments, 40);
  int checked = 0;
  for (const AttainableTarget& t : attainable_targets(model, 3, 7)) {
    SCOPED_TRACE("target " + std::to_string(checked));
    const auto objective = make_target_stiffness_objective(t.stiffness);
    const InverseResult r = solve_inverse(model, t.pose, t.load, *objective, opt);
    ASSERT_TRUE(r.global.has_value());
    EXPECT_TRUE(r.global->coarse_sampling);
    ASSERT_FALSE(r.global->sampling->samples.empty());
    Model coarse = model;
    coarse.discretization.segments = 40;
    EXPECT_EQ(r.global->sampling->samples[0].y.size(), InverseLayout{coarse.passive_joints_per_limb()}.size());
    EXPECT_EQ(r.y.size(), InverseLayout{model.passive_joints_per_limb()}.size());
    expect_meets(r, t);
    ++checked;
  }
  EXPECT_EQ(checked, 3);
}

// Max-stiffness's least-squares residuals do not vanish at its optimum, so
// the refinement's Gauss-Newton stops short of it (at (0, 0.2, 0) along x,
// ~5e-5 above it: the premise). Newton in the chart (step 4) ends at a
// minimum, which is then not polished; a polish by ipopt from there is the
// check: it converges where it starts (inputs within 1e-6, the value within
// 1e-9 relative: two stationarity tolerances). Four directions at one pose,
// and two optima on a prismatic limit (q2 = -0.2 m, the premise) at
// another, where the Newton holds q2 on the limit (within 1e-11 of it);
// and two along phi whose optimum lies on a limit (q3 = 0.2 m, q1 = -0.2 m)
// where, without the limit's curvature, the face looks like a saddle (the
// refinement and the search ended there unconverged before). ~2 s.
TEST(GlobalSearch, ChartNewtonEndsWhereIpoptDoesForMaxStiffness) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the independent polish (PPCM_WITH_IPOPT=OFF)";
  const Model model = default_model();
  const auto manipulator = make_manipulator(model);
  const auto ipopt = make_inverse_backend("ipopt");
  struct Case {
    Pose pose;
    Eigen::Vector3d direction;
    int on_limit;  // the prismatic input at a limit at the optimum (-1: none)
  };
  const Pose centre(0.0, 0.2, 0.0), tilted(-0.03, 0.18, -0.4), turned(0.05, 0.2, 0.3);
  for (const Case& c : {Case{centre, {1, 0, 0}, -1}, Case{centre, {0, 1, 0}, -1}, Case{centre, {0, 0, 1}, -1},
                        Case{centre, {1, 1, 0}, -1}, Case{tilted, {1, 0, 0}, 2}, Case{tilted, {0, 1, 0}, 2},
                        Case{tilted, {0, 0, 1}, 0}, Case{turned, {0, 0, 1}, 4}}) {
    SCOPED_TRACE("pose " + std::to_string(c.pose(0)) + "," + std::to_string(c.pose(1)) + "," +
                 std::to_string(c.pose(2)) + " direction " + std::to_string(c.direction(0)) + "," +
                 std::to_string(c.direction(1)) + "," + std::to_string(c.direction(2)));
    const InverseEquilibrium problem(manipulator, c.pose, Wrench::Zero());
    const auto objective = make_max_stiffness_objective(c.direction, characteristic_length(model));
    GlobalSearchOptions options;
    const GlobalSearchResult g = search_globally(problem, *objective, ipopt.get(), options);
    ASSERT_TRUE(g.found);
    EXPECT_TRUE(g.stationary);
    EXPECT_FALSE(g.polished);
    EXPECT_TRUE(g.analysis.stable);
    for (int i : {0, 2, 4}) {
      const double to_limit = std::min(g.y(i) - model.prismatic_limits.min, model.prismatic_limits.max - g.y(i));
      EXPECT_EQ(to_limit < 1e-11 * characteristic_length(model), i == c.on_limit) << "q" << i / 2 + 1 << " " << g.y(i);
    }
    if (c.pose == centre && c.direction == Eigen::Vector3d(1, 0, 0)) {  // the premise
      options.newton_iterations = 0;
      const GlobalSearchResult refined = search_globally(problem, *objective, nullptr, options);
      ASSERT_TRUE(refined.found);
      EXPECT_FALSE(refined.stationary);
      EXPECT_GT(refined.value, g.value * (1 + 1e-6));
      // Without the Newton the backend polishes (the refinement's test is
      // first order only).
      EXPECT_TRUE(search_globally(problem, *objective, ipopt.get(), options).polished);
    }
    Eigen::VectorXd y = g.y;
    const SolveReport polish = ipopt->solve(problem, *objective, &y);
    EXPECT_TRUE(polish.converged()) << polish.message;
    double f;
    ASSERT_TRUE(objective->evaluate(problem, y, &f, nullptr));
    // Off the limits both are the optimum to round-off of their tests. On
    // a limit ipopt ends up to 1e-8 inside it (in the scaled inputs; the
    // verdict counts the limit active), where the objective is worse by
    // about that much relative (measured 4e-9): 1e-7 there.
    EXPECT_NEAR(f, g.value, (c.on_limit < 0 ? 1e-9 : 1e-7) * g.value);
    EXPECT_LE((y - g.y).head<6>().lpNorm<Eigen::Infinity>(), 1e-6);
  }
}

// At n = 100 the Newton in the chart ends max-stiffness along y at (0, 0.2,
// 0) at a minimum whose value is 7e-12 relative above that of the best
// refined point (the same optimum, evaluated twice). Its verdict must stand
// (no polish): with a strict f <= best it was dropped, and the ipopt polish
// followed. The polish from there confirms the value. ~1 s.
TEST(GlobalSearch, TheNewtonsMinimumStandsAgainstTheNoiseOfTheBestValue) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the independent polish (PPCM_WITH_IPOPT=OFF)";
  Model model = default_model();
  model.discretization.segments = 100;
  const InverseEquilibrium problem(make_manipulator(model), Pose(0.0, 0.2, 0.0), Wrench::Zero());
  const auto objective = make_max_stiffness_objective(Eigen::Vector3d::UnitY(), characteristic_length(model));
  const auto ipopt = make_inverse_backend("ipopt");
  const GlobalSearchResult g = search_globally(problem, *objective, ipopt.get(), GlobalSearchOptions{});
  ASSERT_TRUE(g.found);
  EXPECT_TRUE(g.coarse_sampling);
  EXPECT_TRUE(g.stationary);
  EXPECT_FALSE(g.polished);
  EXPECT_TRUE(g.analysis.stable);
  Eigen::VectorXd y = g.y;
  const SolveReport polish = ipopt->solve(problem, *objective, &y);
  ASSERT_TRUE(polish.converged()) << polish.message;
  double f;
  ASSERT_TRUE(objective->evaluate(problem, y, &f, nullptr));
  EXPECT_NEAR(f, g.value, 1e-9 * g.value);  // both at the optimum, to their tests' round-off
}

// A coarse candidate's wrenches are lifted onto the fine model's rails by a
// homotopy (global_search.cpp, lift_onto_rails). One projection of the
// whole offset moved the best candidate of max-stiffness along y at (0,
// 0.2, 0) to another sheet at n = 500 (psi1 from -0.50 to 1.98 rad), and
// the search then ended far from the optimum that n = 100 finds, and
// polished for over 30 s. Now n = 500 finds that optimum, a minimum by the
// chart's Newton: the same inputs to 1e-3 (the two discretisations' own
// difference is ~2e-5 here) and the same value to 1 %. ~1.5 s (minutes
// where the lift fails).
TEST(GlobalSearch, TheLiftedCandidatesStayOnTheirSheet) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the polish (PPCM_WITH_IPOPT=OFF)";
  const auto ipopt = make_inverse_backend("ipopt");
  const auto objective = make_max_stiffness_objective(Eigen::Vector3d::UnitY(), characteristic_length(default_model()));
  std::vector<GlobalSearchResult> found;
  for (const int segments : {100, 500}) {
    Model model = default_model();
    model.discretization.segments = segments;
    const InverseEquilibrium problem(make_manipulator(model), Pose(0.0, 0.2, 0.0), Wrench::Zero());
    found.push_back(search_globally(problem, *objective, ipopt.get(), GlobalSearchOptions{}));
    const GlobalSearchResult& g = found.back();
    ASSERT_TRUE(g.found && !g.time_limit_reached) << segments;
    EXPECT_TRUE(g.coarse_sampling);
    EXPECT_TRUE(g.stationary) << segments;
    EXPECT_FALSE(g.polished) << segments;
  }
  EXPECT_LT((found[0].y.head<6>() - found[1].y.head<6>()).lpNorm<Eigen::Infinity>(), 1e-3)
      << found[0].y.head<6>().transpose() << "\n" << found[1].y.head<6>().transpose();
  EXPECT_NEAR(found[1].value, found[0].value, 0.01 * found[0].value);
}

// The chart's Newton holds an input for its step where the step would
// cross the input's limit; at its end it may sit off that limit with the
// gradient not pushing it (multiplier ~1e-11). The optimality test then
// takes that input as free. Requiring every held input's multiplier to count
// left this unattainable target (seed 1, target 0 of the study, n = 100)
// unfinished, and the ipopt polish followed (37 s at n = 1000). Now a
// minimum by the Newton, with the value an ipopt polish from it ends at
// (1e-7: ipopt ends 1e-8 inside the limit that stays held). ~1 s.
TEST(GlobalSearch, AnInputHeldOffItsLimitWithoutMultiplierIsFree) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the polish (PPCM_WITH_IPOPT=OFF)";
  Model model = default_model();
  model.discretization.segments = 100;
  const AttainableTarget t = attainable_targets(model, 1, 1)[0];
  const InverseEquilibrium problem(make_manipulator(model), t.pose, t.load);
  const auto objective = make_target_stiffness_objective(t.stiffness);
  const auto ipopt = make_inverse_backend("ipopt");
  const GlobalSearchResult g = search_globally(problem, *objective, ipopt.get(), GlobalSearchOptions{});
  ASSERT_TRUE(g.found);
  EXPECT_FALSE(g.met);  // unattainable at this n: the sampling misses its sheet (README)
  EXPECT_TRUE(g.stationary);
  EXPECT_FALSE(g.polished);
  Eigen::VectorXd y = g.y;
  const SolveReport polish = ipopt->solve(problem, *objective, &y);
  ASSERT_TRUE(polish.converged()) << polish.message;
  double f;
  ASSERT_TRUE(objective->evaluate(problem, y, &f, nullptr));
  EXPECT_NEAR(f, g.value, 1e-7 * g.value);
}

// On a coarse sampling (n = 200 searched on n = 40) the candidates are
// refined on the coarse model and only the best fine_candidates again at
// n = 200: the max-stiffness optimum along x is the one a search on the
// model's own sampling finds (all 64 candidates refined at n = 200), to
// 1e-9 relative (two stationary points of one basin). ~3 s.
TEST(GlobalSearch, TheCoarseRefinementFindsTheFineSearchsMaxStiffness) {
  Model model = default_model();
  model.discretization.segments = 200;
  const InverseEquilibrium problem(make_manipulator(model), Pose(0.0, 0.2, 0.0), Wrench::Zero());
  const auto objective = make_max_stiffness_objective(Eigen::Vector3d::UnitX(), characteristic_length(model));
  GlobalSearchOptions options;
  options.use_cache = false;
  const GlobalSearchResult coarse = search_globally(problem, *objective, nullptr, options);
  options.sampling_segments = 0;
  const GlobalSearchResult fine = search_globally(problem, *objective, nullptr, options);
  ASSERT_TRUE(coarse.found && fine.found);
  EXPECT_TRUE(coarse.coarse_sampling);
  EXPECT_FALSE(fine.coarse_sampling);
  EXPECT_TRUE(coarse.stationary && fine.stationary);
  EXPECT_TRUE(coarse.analysis.stable);
  EXPECT_NEAR(coarse.value, fine.value, 1e-9 * fine.value);
  EXPECT_EQ(coarse.y.size(), fine.y.size());
}

// The cache holds quick samplings too, and a request 1 mm from a cached
// pose moves one's samples there without a walk: such a sampling is no
// whole set, so an unattainable target there is still sought in the whole
// sampling (about as many samples as at the first pose). ~2 s.
TEST(GlobalSearch, AQuickSamplingMovedToANearbyPoseIsNotTakenForTheWholeSet) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  clear_redundancy_cache();
  const Model model = default_model();
  const auto objective = make_target_stiffness_objective(Eigen::Vector3d(3000, 3000, 3).asDiagonal());
  const InverseResult first = solve_inverse(model, Pose(0.0, 0.2, 0.0), Wrench::Zero(), *objective, {});
  const InverseResult near = solve_inverse(model, Pose(0.001, 0.2, 0.0), Wrench::Zero(), *objective, {});
  ASSERT_TRUE(first.global.has_value() && near.global.has_value());
  EXPECT_FALSE(first.global->met);
  EXPECT_FALSE(near.global->quick);
  EXPECT_TRUE(near.global->sampling->reused);  // the premise: the cache moved a sampling here
  EXPECT_GT(near.global->sampling->samples.size(), first.global->sampling->samples.size() * 8 / 10);
  clear_redundancy_cache();
}

// A target out of reach at this pose (the greatest stiffness along phi in
// reach is ~9 N m/rad, along x the least is ~1 N/m: 3000, 3000, 3 asks for
// a combination no stable actuation has): the answer is the nearest attainable point in
// the objective's metric, exit status infeasible, stable, and no worse than
// the best of 20 local ipopt solves from random start inputs.
TEST(GlobalSearch, NearestAttainableIsNoWorseThanTwentyLocalStarts) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, solve_inverse's default (PPCM_WITH_IPOPT=OFF)";
  const Model model = default_model();
  const Pose pose(0.0, 0.2, 0.0);
  const Eigen::Matrix3d K = Eigen::Vector3d(3000, 3000, 3).asDiagonal();
  const auto objective = make_target_stiffness_objective(K);
  const InverseResult global = solve_inverse(model, pose, Wrench::Zero(), *objective, {});
  EXPECT_EQ(global.report.status, SolveStatus::kInfeasible) << global.report.message;
  ASSERT_TRUE(global.has_point && global.equilibrium.analysis.stable);
  // Not met in the quick sampling, so the whole one was searched.
  ASSERT_TRUE(global.global.has_value());
  EXPECT_FALSE(global.global->quick);
  EXPECT_GT(global.global->sampling->node_solves, InverseSolveOptions().global.quick_nodes);
  std::mt19937 rng(3);
  double best_local = INFINITY;
  int local_answers = 0;
  for (int k = 0; k < 20; ++k) {
    Inputs u;
    for (int i = 0; i < 6; ++i)
      u(i) = std::uniform_real_distribution<double>(-1, 1)(rng) * (i % 2 ? 1.0 : 0.1);
    InverseSolveOptions opt;
    opt.search = InverseSearch::kLocal;
    opt.start_inputs = u;
    const InverseResult r = solve_inverse(model, pose, Wrench::Zero(), *objective, opt);
    // Every local answer that is a stable equilibrium at the pose counts.
    if (r.has_point && r.equilibrium.report.converged() && r.equilibrium.analysis.stable &&
        r.pose_error.lpNorm<Eigen::Infinity>() <= 1e-8) {
      ++local_answers;
      best_local = std::min(best_local, r.objective_value.value());
    }
  }
  ASSERT_GT(local_answers, 0);
  // 1e-9 relative: two converged optima of the same basin differ by round-off.
  EXPECT_LE(global.objective_value.value(), best_local * (1 + 1e-9)) << local_answers << " local answers";
}

// stiffness-range at one pose: the greatest stiffness along x is at least
// what the max-stiffness inverse finds (1e-6: the stationarity tolerances
// of two polished optima), each extreme round-trips (an independent forward
// solve from the guessed pose finds that equilibrium and that stiffness),
// and the least is below the greatest.
TEST(StiffnessRange, BracketsTheMaxStiffnessInverseAndRoundTrips) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, stiffness_range's polish (PPCM_WITH_IPOPT=OFF)";
  const Model model = default_model();
  const Pose pose(0.0, 0.2, 0.0);
  const StiffnessRangeResult range = stiffness_range(model, pose, Wrench::Zero(), {Eigen::Vector3d::UnitX()});
  ASSERT_TRUE(range.report.converged()) << range.report.message;
  const DirectionRange& x = range.directions[0];
  const auto objective = make_max_stiffness_objective(Eigen::Vector3d::UnitX(), characteristic_length(model));
  const InverseResult inverse = solve_inverse(model, pose, Wrench::Zero(), *objective, {});
  ASSERT_TRUE(inverse.report.converged()) << inverse.report.message;
  EXPECT_GE(x.greatest.stiffness, (1 - 1e-6) / inverse.equilibrium.analysis.compliance(0, 0));
  EXPECT_LT(x.least.stiffness, x.greatest.stiffness);
  for (const StiffnessExtreme* e : {&x.least, &x.greatest}) {
    ForwardSolveOptions opt;
    opt.guess_pose = pose;
    const ForwardResult f = solve_forward(model, e->inputs, Wrench::Zero(), opt);
    ASSERT_TRUE(f.report.converged()) << f.report.message;
    const ForwardLayout FL{model.passive_joints_per_limb()};
    if ((f.state.segment<3>(FL.pose()) - pose).lpNorm<Eigen::Infinity>() > 1e-7) continue;  // another mode
    // The same equilibrium: its stiffness along x to 1e-6 relative.
    EXPECT_NEAR(1.0 / f.analysis.compliance(0, 0), e->stiffness, 1e-6 * e->stiffness);
  }
}

// Bad sampling and search options are refused by name, before any work.
TEST(RedundancySampling, RefusesBadStressedSeedAndQuickStageOptions) {
  const auto manipulator = make_manipulator(default_model());
  RedundancySamplingOptions o;
  o.stressed_seeds = -1;
  std::string why;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("stressed_seeds must be >= 0, got -1"), std::string::npos) << why;
  o = RedundancySamplingOptions();
  o.stressed_range = 0.5 * o.seed_range;
  EXPECT_FALSE(o.validate(&why));
  EXPECT_NE(why.find("stressed_range must be at least seed_range"), std::string::npos) << why;
  EXPECT_THROW(sample_redundancy(manipulator, Pose(0, 0.2, 0), Wrench::Zero(), o), std::invalid_argument);
  o.stressed_range = std::nan("");
  EXPECT_FALSE(o.validate(&why));
  o.stressed_seeds = 0;  // then the range is not used
  EXPECT_TRUE(o.validate(&why)) << why;
  GlobalSearchOptions g;
  EXPECT_TRUE(g.validate(&why));
  g.quick_nodes = -3;
  EXPECT_FALSE(g.validate(&why));
  EXPECT_NE(why.find("quick_nodes must be >= 0, got -3"), std::string::npos) << why;
  g = GlobalSearchOptions();
  g.sampling_segments = -1;
  EXPECT_FALSE(g.validate(&why));
  EXPECT_NE(why.find("sampling_segments must be >= 0, got -1"), std::string::npos) << why;
  g = GlobalSearchOptions();
  g.fine_candidates = 0;
  EXPECT_FALSE(g.validate(&why));
  EXPECT_NE(why.find("fine_candidates must be >= 1, got 0"), std::string::npos) << why;
  g = GlobalSearchOptions();
  g.newton_iterations = -2;
  EXPECT_FALSE(g.validate(&why));
  EXPECT_NE(why.find("newton_iterations must be >= 0, got -2"), std::string::npos) << why;
}

// The cache: a repeated request is the same sampling; a request 1 mm away
// is seeded by it (no random seeds) and samples about as much.
TEST(RedundancyCache, RepeatsAndNearbyPosesReuseTheSampling) {
  clear_redundancy_cache();
  const auto manipulator = make_manipulator(default_model());
  const RedundancySamplingOptions o;
  const auto first = cached_redundancy(manipulator, Pose(0, 0.2, 0), Wrench::Zero(), o);
  EXPECT_EQ(cached_redundancy(manipulator, Pose(0, 0.2, 0), Wrench::Zero(), o).get(), first.get());
  const auto near = cached_redundancy(manipulator, Pose(0.001, 0.2, 0), Wrench::Zero(), o);
  EXPECT_TRUE(near->reused);
  EXPECT_FALSE(first->reused);
  EXPECT_GT(near->samples.size(), first->samples.size() * 8 / 10);
  EXPECT_LT(near->time_s, first->time_s);
}

// Tracking targets that change along a path and are attainable at each
// pose (the K of the equilibria along an input path): every pose meets its
// target (1 % in every principal direction of an independent forward
// solve's stiffness), most of them warm by the chart's refinement alone (a
// pose where the previous answer's branch does not reach the target goes
// cold: at most two here).
TEST(InverseTracking, FollowsAttainableTargetsWarm) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the tracker's default (PPCM_WITH_IPOPT=OFF)";
  const Model model = default_model();
  const auto manipulator = make_manipulator(model);
  const ForwardLayout FL{model.passive_joints_per_limb()};
  const Wrench load(0.2, -1.0, 0.0);
  std::vector<Pose> poses;
  std::vector<std::unique_ptr<InverseObjective>> owned;
  std::vector<const InverseObjective*> objectives;
  std::vector<Eigen::Matrix3d> targets;
  Inputs u = (Inputs() << -0.07, 0.15, 0.01, -0.1, 0.06, 0.25).finished();
  ForwardSolveOptions along;  // each equilibrium continued from the previous one: one branch
  for (int k = 0; k <= 10; ++k, u(0) += 0.002, u(3) += 0.01) {
    const ForwardResult f = solve_forward(manipulator, u, load, along);
    along.guess_state = f.state;
    ASSERT_TRUE(f.report.converged() && f.analysis.stiffness) << k;
    poses.push_back(f.state.segment<3>(FL.pose()));
    targets.push_back(*f.analysis.stiffness);
    owned.push_back(make_target_stiffness_objective(targets.back()));
    objectives.push_back(owned.back().get());
  }
  const std::vector<TrackedPose> track = track_inverse(model, poses, load, objectives);
  int warm = 0;
  for (size_t k = 0; k < track.size(); ++k) {
    ASSERT_TRUE(track[k].report.converged()) << k << ": " << track[k].report.message;
    warm += track[k].warm && !track[k].polished;
    ForwardSolveOptions opt;
    opt.guess_pose = poses[k];
    const ForwardResult f = solve_forward(manipulator, track[k].inputs, load, opt);
    ASSERT_TRUE(f.report.converged() && f.analysis.stiffness) << k;
    EXPECT_LE((f.state.segment<3>(FL.pose()) - poses[k]).lpNorm<Eigen::Infinity>(), 1e-8) << k;
    EXPECT_LE(stiffness_mismatch(*f.analysis.stiffness, targets[k]).largest(), 0.01) << k;
  }
  EXPECT_GE(warm, int(poses.size()) - 3);
}

// Tracking max-stiffness along x over a 2 cm path: every pose after the
// first answered warm (refined, then polished by ipopt), and each is a local
// optimum: ipopt from it again improves by no more than 1e-6 relative.
TEST(InverseTracking, MaxStiffnessAnswersAreLocalOptima) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the tracker's default (PPCM_WITH_IPOPT=OFF)";
  const Model model = default_model();
  std::vector<Pose> poses;
  for (int k = 0; k <= 5; ++k) poses.push_back(Pose(0.004 * k, 0.2, 0.0));
  const auto objective = make_max_stiffness_objective(Eigen::Vector3d::UnitX(), characteristic_length(model));
  const std::vector<TrackedPose> track = track_inverse(model, poses, Wrench::Zero(), *objective);
  ASSERT_EQ(track.size(), poses.size());
  int warm = 0;
  for (size_t k = 0; k < track.size(); ++k) {
    ASSERT_TRUE(track[k].report.converged()) << k << ": " << track[k].report.message;
    if (!track[k].warm) continue;
    ++warm;
    const InverseEquilibrium problem(model, poses[k], Wrench::Zero());
    Eigen::VectorXd y = track[k].y;
    double before, after;
    ASSERT_TRUE(objective->evaluate(problem, y, &before, nullptr));
    const SolveReport polish = make_inverse_backend("ipopt")->solve(problem, *objective, &y);
    if (polish.converged() && objective->evaluate(problem, y, &after, nullptr)) {
      EXPECT_GE(after, before * (1 - 1e-6)) << "pose " << k;
    }
  }
  EXPECT_EQ(warm, int(poses.size()) - 1);
}

}  // namespace
