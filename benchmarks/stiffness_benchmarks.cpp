// Stiffness shaping in the harness (Google Benchmark), at n = 20, 60, 100:
//   stiffness/global/cold/n   one ppcm::solve_inverse of an attainable target
//                             stiffness (the K of a known equilibrium at its
//                             own pose), no cached sampling: the global search
//                             from nothing.
//   stiffness/max/cold/n      one ppcm::solve_inverse of max-stiffness along x
//                             at the same pose, no cached sampling (n = 20,
//                             100, 1000: the sampling and the first
//                             refinements on n = 40 above n = 40).
//   stiffness/track/n         one step of InverseTracker along a path of
//                             attainable targets (the K of the equilibria
//                             along an input path), warm from the previous
//                             step: the control-loop use.
//   stiffness/range/n         one ppcm::stiffness_range (x, y, phi) at a pose,
//                             no cached sampling.
//   forward/newton/warm/n     the closed-form Newton forward solve from its
//                             own answer: the unit the others are read in.
// Counters: converged (0/1; for track, every step), samples; for the cold
// search, the walk's moves and whether the quick sampling met the target;
// for max-stiffness, whether the backend polished (0: the chart's Newton
// ended at a minimum).
#include <optional>

#include <benchmark/benchmark.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/inverse_tracking.hpp"
#include "ppcm/solvers/redundancy_sampling.hpp"
#include "ppcm/solvers/registry.hpp"
#include "ppcm/solvers/stiffness_range.hpp"

namespace {

using namespace ppcm;

const Wrench kLoad(0.2, -1.0, 0.0);

Model model_with(int segments) {
  Model m = default_model();
  m.discretization.segments = segments;
  return m;
}

// Equilibria along an input path, each continued from the previous (one
// branch): their poses and stiffnesses.
struct PathOfTargets {
  std::vector<Pose> poses;
  std::vector<Eigen::Matrix3d> K;
  std::vector<Eigen::VectorXd> states;
  Inputs first_inputs;
};
std::optional<PathOfTargets> targets_along_a_path(const Model& m, int points) {
  const auto manipulator = make_manipulator(m);
  const ForwardLayout FL{m.passive_joints_per_limb()};
  PathOfTargets p;
  Inputs u = (Inputs() << -0.07, 0.15, 0.01, -0.1, 0.06, 0.25).finished();
  p.first_inputs = u;
  ForwardSolveOptions along;
  for (int k = 0; k < points; ++k, u(0) += 0.001, u(3) += 0.005) {
    const ForwardResult f = solve_forward(manipulator, u, kLoad, along);
    if (!f.report.converged() || !f.analysis.stiffness) return std::nullopt;
    along.guess_state = f.state;
    p.poses.push_back(f.state.segment<3>(FL.pose()));
    p.K.push_back(*f.analysis.stiffness);
    p.states.push_back(f.state);
  }
  return p;
}

// Cold solve_inverse calls (no cached sampling) of `objective` at `pose`,
// timed; the last result, with the counters converged and samples set.
InverseResult time_cold_solves(benchmark::State& state, const Model& m, const Pose& pose,
                               const InverseObjective& objective) {
  InverseSolveOptions opt;
  opt.global.use_cache = false;
  InverseResult r;
  for (auto _ : state) {
    r = solve_inverse(m, pose, kLoad, objective, opt);
    benchmark::DoNotOptimize(r.y.data());
  }
  state.counters["converged"] = r.report.converged();
  state.counters["samples"] = r.global ? double(r.global->sampling->samples.size()) : 0.0;
  return r;
}

void global_cold(benchmark::State& state) {
  const Model m = model_with(int(state.range(0)));
  const auto path = targets_along_a_path(m, 1);
  if (!path) return state.SkipWithError("no known equilibrium");
  const InverseResult r = time_cold_solves(state, m, path->poses[0], *make_target_stiffness_objective(path->K[0]));
  state.counters["walk_moves"] = r.global ? double(r.global->sampling->node_solves) : 0.0;
  state.counters["quick"] = r.global && r.global->quick;  // met in the quick sampling
}
BENCHMARK(global_cold)->Name("stiffness/global/cold")->Arg(20)->Arg(60)->Arg(100)->Unit(benchmark::kMillisecond);

void max_cold(benchmark::State& state) {
  const Model m = model_with(int(state.range(0)));
  const auto path = targets_along_a_path(m, 1);
  if (!path) return state.SkipWithError("no known equilibrium");
  const auto objective = make_max_stiffness_objective(Eigen::Vector3d::UnitX(), characteristic_length(m));
  const InverseResult r = time_cold_solves(state, m, path->poses[0], *objective);
  state.counters["polished"] = r.global && r.global->polished;
}
BENCHMARK(max_cold)->Name("stiffness/max/cold")->Arg(20)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

void track(benchmark::State& state) {
  const Model m = model_with(int(state.range(0)));
  const int points = 20;
  const auto path = targets_along_a_path(m, points);
  if (!path) return state.SkipWithError("no path of equilibria");
  std::vector<std::unique_ptr<InverseObjective>> objectives;
  for (const auto& K : path->K) objectives.push_back(make_target_stiffness_objective(K));
  InverseTracker tracker(m, kLoad);
  // The first step (cold, global) outside the timing; then back and forth.
  if (!tracker.step(path->poses[0], *objectives[0]).report.converged()) return state.SkipWithError("no first answer");
  int k = 0, direction = 1, failures = 0, cold = 0;
  for (auto _ : state) {
    if (k + direction < 0 || k + direction >= points) direction = -direction;
    k += direction;
    const TrackedPose t = tracker.step(path->poses[k], *objectives[k]);
    failures += !t.report.converged();
    cold += !t.warm;
  }
  state.counters["converged"] = failures == 0;
  state.counters["cold_steps"] = cold;
}
BENCHMARK(track)->Name("stiffness/track")->Arg(20)->Arg(60)->Arg(100)->Unit(benchmark::kMillisecond);

void range(benchmark::State& state) {
  const Model m = model_with(int(state.range(0)));
  const auto path = targets_along_a_path(m, 1);
  if (!path) return state.SkipWithError("no known equilibrium");
  StiffnessRangeResult r;
  for (auto _ : state) {
    clear_redundancy_cache();
    r = stiffness_range(m, path->poses[0], kLoad,
                        {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()});
    benchmark::DoNotOptimize(r.directions.data());
  }
  state.counters["converged"] = r.report.converged();
  state.counters["samples"] = r.sampling ? double(r.sampling->samples.size()) : 0.0;
}
BENCHMARK(range)->Name("stiffness/range")->Arg(20)->Arg(60)->Arg(100)->Unit(benchmark::kMillisecond);

void forward_warm(benchmark::State& state) {
  const Model m = model_with(int(state.range(0)));
  const auto path = targets_along_a_path(m, 1);
  if (!path) return state.SkipWithError("no known equilibrium");
  const ForwardEquilibrium problem(m, path->first_inputs, kLoad);
  const auto newton = make_forward_backend("newton");
  SolveReport rep;
  for (auto _ : state) {
    Eigen::VectorXd x = path->states[0];
    rep = newton->solve(problem, &x);
    benchmark::DoNotOptimize(x.data());
  }
  state.counters["converged"] = rep.converged();
}
BENCHMARK(forward_warm)->Name("forward/newton/warm")->Arg(20)->Arg(60)->Arg(100)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
