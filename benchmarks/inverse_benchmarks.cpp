// The inverse problem in the harness.
//   inverse/track/newton/n     one `nearest` solve of a path of poses (a
//                              circle of 5 mm and 0.05 rad around (0, 0.24,
//                              0)), from the previous solution with the
//                              previous inputs as reference: the 1 kHz
//                              control-loop use.
//   inverse/<objective>/<backend>/n
//                              a whole ppcm::solve_inverse from the home
//                              inputs (cold start: tracking, optimisation,
//                              round trip) at the pose of a known
//                              equilibrium, whose K is the stiffness target.
// Counters: converged (0/1), iterations, objective value.
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include <benchmark/benchmark.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/inverse_solve.hpp"

namespace {

using namespace ppcm;

const Pose kCentre(0.0, 0.24, 0.0);

Pose on_circle(int k, int points) {
  const double a = 2 * M_PI * k / points;
  return kCentre + Pose(0.005 * std::cos(a), 0.005 * std::sin(a), 0.05 * std::sin(a));
}

void track(benchmark::State& state) {
  Model m = default_model();
  m.discretization.segments = static_cast<int>(state.range(0));
  const int points = 100;
  // The first point of the path, solved once outside the timing.
  NearestObjective home(straight_configuration(m).inputs, characteristic_length(m));
  InverseResult first = solve_inverse(m, on_circle(0, points), Wrench::Zero(), home, {});
  if (!first.report.converged()) {
    state.SkipWithError(("no start on the path: " + first.report.message).c_str());
    return;
  }
  auto newton = make_inverse_backend("newton");
  // Built once, as a control loop would: the chains do not change along the path.
  const std::shared_ptr<const Manipulator> manipulator = make_manipulator(m);
  Eigen::VectorXd y = first.y;
  int k = 0, failures = 0, iterations = 0;
  for (auto _ : state) {
    k = (k + 1) % points;
    InverseEquilibrium problem(manipulator, on_circle(k, points), Wrench::Zero());
    NearestObjective previous(y.head<6>(), characteristic_length(m));
    const SolveReport rep = newton->solve(problem, previous, &y);
    failures += !rep.converged();
    iterations += rep.iterations;
    benchmark::DoNotOptimize(y.data());
  }
  state.counters["converged"] = failures == 0 ? 1 : 0;
  state.counters["iterations"] = benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
}
BENCHMARK(track)->Name("inverse/track/newton")->Arg(10)->Arg(20)->Arg(40)->Unit(benchmark::kMicrosecond);

// The pose of a known equilibrium, whose stiffness is then an attainable target.
struct Known {
  Pose pose;
  Eigen::Matrix3d K;
};
std::optional<Known> known_equilibrium(const Model& m) {
  Inputs u;
  u << -0.09, 0.1, 0.05, -0.1, 0.02, 0.15;
  const ForwardResult f = solve_forward(m, u, Wrench::Zero(), {});
  if (!f.report.converged() || !f.analysis.stiffness) return std::nullopt;
  return Known{f.state.tail<3>(), *f.analysis.stiffness};
}

void cold(benchmark::State& state, const std::string& objective_name, const std::string& backend) {
  Model m = default_model();
  m.discretization.segments = static_cast<int>(state.range(0));
  const double l = characteristic_length(m);
  const std::optional<Known> known = known_equilibrium(m);
  if (!known) {
    state.SkipWithError("no known equilibrium");
    return;
  }
  const Pose pose = known->pose;
  std::unique_ptr<InverseObjective> objective;
  if (objective_name == "nearest") objective = make_nearest_objective(straight_configuration(m).inputs, l);
  if (objective_name == "min-energy") objective = make_min_energy_objective();
  if (objective_name == "max-stiffness") objective = make_max_stiffness_objective(Eigen::Vector3d(1, 0, 0), l);
  if (objective_name == "target-stiffness") objective = make_target_stiffness_objective(known->K);
  InverseSolveOptions opt;
  opt.solver = backend;
  InverseResult r;
  for (auto _ : state) {
    r = solve_inverse(m, pose, Wrench::Zero(), *objective, opt);
    benchmark::DoNotOptimize(r.y.data());
  }
  state.counters["converged"] = r.report.converged() ? 1 : 0;
  state.counters["iterations"] = r.report.iterations;
  // NaN where there is none (see "converged"): min-energy can be negative.
  state.counters["objective"] = r.objective_value.value_or(std::numeric_limits<double>::quiet_NaN());
}

int register_all() {
  for (const std::string& backend : inverse_backend_names())
    for (const char* objective : {"nearest", "min-energy", "target-stiffness", "max-stiffness"}) {
      auto probe = make_inverse_backend(backend);
      const bool nearest = std::string(objective) == "nearest";
      if (!nearest && !probe->supports(*make_min_energy_objective())) continue;
      if (nearest && !probe->supports(NearestObjective(Inputs::Zero(), 1.0))) continue;
      benchmark::RegisterBenchmark(("inverse/" + std::string(objective) + "/" + backend).c_str(),
                                   [objective, backend](benchmark::State& s) { cold(s, objective, backend); })
          ->Arg(20)
          ->Unit(benchmark::kMillisecond);
    }
  return 0;
}
const int registered = register_all();

}  // namespace

BENCHMARK_MAIN();
