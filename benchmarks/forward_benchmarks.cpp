// One forward solve per benchmark iteration, for every backend of the
// registry x segments n x start:
//   warm  from the equilibrium perturbed by 1 % in every unknown (tracking),
//   home  from the straight home state, at loaded bent inputs (a cold start).
// Counters: iterations, converged (0/1), final forward residual. Times are
// compared as ratios against newton-dense of the same run (report.py).
#include <cmath>
#include <string>

#include <benchmark/benchmark.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace {

using namespace ppcm;

struct Fixture {
  Model model;
  Inputs u;
  Wrench load;
  Eigen::VectorXd equilibrium, warm, home;
};

// The reference equilibrium for n segments (continuation with newton).
const Fixture& fixture(int n) {
  static std::map<int, Fixture> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  Fixture f;
  f.model = default_model();
  f.model.discretization.segments = n;
  f.u << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2;
  f.load = Wrench(1, -2, 0.05);
  const ForwardResult r = solve_forward(f.model, f.u, f.load, {});
  if (!r.report.converged()) throw std::runtime_error("no reference equilibrium: " + r.report.message);
  f.equilibrium = r.state;
  f.warm = r.state;
  for (int i = 0; i < f.warm.size(); ++i) f.warm(i) += 0.01 * (0.1 + std::abs(f.warm(i))) * std::sin(2.3 * i + 1.0);
  ForwardEquilibrium p(f.model, f.u, f.load);
  f.home = p.straight_state(straight_configuration(f.model).pose);
  return cache.emplace(n, f).first->second;
}

void forward_solve(benchmark::State& state, const std::string& backend_name, bool warm) {
  const Fixture& f = fixture(static_cast<int>(state.range(0)));
  ForwardEquilibrium problem(f.model, f.u, f.load);
  auto backend = make_forward_backend(backend_name);
  SolveReport rep;
  Eigen::VectorXd x;
  for (auto _ : state) {
    x = warm ? f.warm : f.home;
    rep = backend->solve(problem, &x);
    benchmark::DoNotOptimize(x.data());
  }
  const ForwardLayout& L = problem.layout();
  const bool same = rep.converged() &&
                    (x.segment<3>(L.pose()) - f.equilibrium.segment<3>(L.pose())).lpNorm<Eigen::Infinity>() < 1e-6;
  state.counters["iterations"] = rep.iterations;
  state.counters["converged"] = rep.converged() ? 1 : 0;
  state.counters["same_equilibrium"] = same ? 1 : 0;  // a cold start may land elsewhere
  state.counters["residual"] = rep.residual_inf;
  state.counters["n"] = static_cast<double>(state.range(0));
}

int register_all() {
  for (const std::string& name : forward_backend_names())
    for (const bool warm : {true, false}) {
      auto* b = benchmark::RegisterBenchmark(("forward/" + name + "/" + (warm ? "warm" : "home")).c_str(),
                                             [name, warm](benchmark::State& s) { forward_solve(s, name, warm); });
      for (int n : {5, 10, 20, 40, 80, 160}) b->Arg(n);
      b->Unit(benchmark::kMicrosecond);
    }
  return 0;
}
const int registered = register_all();

}  // namespace

BENCHMARK_MAIN();
