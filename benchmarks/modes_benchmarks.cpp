// The working-modes tools, timed (Google Benchmark; goals of the working-
// modes work at n = 20: modes <= 50 ms for the seeded set, path <= 0.2 ms
// per point, a cold stable inverse <= 20 ms):
//   modes/newton/N     find_modes at the mirror-symmetric inputs
//                      (-0.04, -0.3, 0, 0, 0.04, 0.3): 6 equilibria
//   path/load_fold_snap/N    follow_path on a compressive ramp with a fold
//                            and a snap (locating both included)
//   path/inputs_and_load/N   a bent input and load path, n = 20..5120 (a
//                            point costs O(n))
//                            counters: points, events, CPU time per point
//   inverse/stable/N   solve_inverse (ipopt, nearest) at a slightly lowered
//                      pose, cold, with its stability checks
#include <benchmark/benchmark.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/modes.hpp"
#include "ppcm/solvers/path.hpp"

namespace {

using namespace ppcm;

Model model_with(int n) {
  Model m = default_model();
  m.discretization.segments = n;
  return m;
}

Inputs mirror_inputs() { return (Inputs() << -0.04, -0.3, 0.0, 0.0, 0.04, 0.3).finished(); }

void modes(benchmark::State& state) {
  const auto manipulator = make_manipulator(model_with(static_cast<int>(state.range(0))));
  ModesResult r;
  for (auto _ : state) r = find_modes(manipulator, mirror_inputs(), Wrench::Zero(), {});
  state.counters["modes"] = static_cast<double>(r.modes.size());
  state.counters["stable"] = r.num_stable();
  state.counters["starts"] = r.starts_tried;
}
BENCHMARK(modes)->Name("modes/newton")->Arg(20)->Arg(40)->Unit(benchmark::kMillisecond);

void path(benchmark::State& state, const Inputs& u0, const Inputs& u1, const Wrench& f1) {
  const auto manipulator = make_manipulator(model_with(static_cast<int>(state.range(0))));
  const ForwardResult start = solve_forward(manipulator, u0, Wrench::Zero(), {});
  PathResult r;
  for (auto _ : state) r = follow_path(manipulator, start, u1, f1, {});
  state.counters["points"] = static_cast<double>(r.points.size());
  state.counters["events"] = static_cast<double>(r.events.size());
  state.counters["converged"] = r.converged() ? 1 : 0;
  state.counters["per_point_s"] = benchmark::Counter(static_cast<double>(r.points.size()),
                                                     benchmark::Counter::kIsIterationInvariantRate |
                                                         benchmark::Counter::kInvert);
}
const Inputs kUpright = (Inputs() << -0.05, 0.1, 0.0, 0.0, 0.05, -0.1).finished();
const Inputs kBentFrom = (Inputs() << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2).finished();
const Inputs kBentTo = (Inputs() << -0.04, 0.2, 0.01, 0.0, 0.06, -0.3).finished();
BENCHMARK_CAPTURE(path, load, kUpright, kUpright, Wrench(0.45, -9, 0))
    ->Name("path/load_fold_snap")->Arg(20)->Arg(80)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(path, inputs, kBentFrom, kBentTo, Wrench(0.5, -1, 0.02))
    ->Name("path/inputs_and_load")->Arg(20)->Arg(80)->Arg(320)->Arg(1280)->Arg(5120)->Unit(benchmark::kMillisecond);

void stable_inverse(benchmark::State& state) {
  const Model m = model_with(static_cast<int>(state.range(0)));
  const auto nearest = make_objective("nearest", m, {straight_configuration(m).inputs, {}, 0.01, {}});
  InverseResult r;
  for (auto _ : state) r = solve_inverse(m, Pose(0.01, 0.235, 0.0), Wrench::Zero(), *nearest, {});
  state.counters["converged"] = r.report.converged() ? 1 : 0;
  state.counters["stable"] = r.equilibrium.analysis.stable ? 1 : 0;
}
BENCHMARK(stable_inverse)->Name("inverse/stable")->Arg(20)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
