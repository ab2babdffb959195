// One forward solve per benchmark iteration, for every backend of the
// registry x segments n x start:
//   warm  from the equilibrium perturbed by 1 % in every unknown (tracking),
//   home  from the straight home state, at loaded bent inputs (a cold start).
// Counters: iterations, converged (0/1), same_equilibrium (0/1), final
// forward residual, n. Times are compared as ratios against newton-dense of
// the same run (report.py).
#include <cmath>
#include <map>
#include <stdexcept>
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

// The largest n per backend and start: where one solve stays below about
// 0.5 s, so that a full run stays reasonable (one solve measured on the
// development machine, at the cap; in brackets the next n or an estimate):
//   newton-dense   warm 320: 0.25 s            home 160: 0.12 s (320: ~0.8 s)
//   ceres          warm 160: 0.12 s (320: ~1 s)  home 40: 0.06 s (80: ~0.5 s)
//   ceres-sparse   warm 320: 0.26 s (640: 3.7 s) home 80: 0.06 s (160: 0.7 s)
//   ceres-numeric  warm 80: ~0.04 s            home 40: ~0.15 s
//   nlopt          warm 80: 0.13 s             home 40: 0.05 s (80: ~0.4 s)
//   nlopt-auglag   warm 20: 0.02 s             home 10
//   ipopt(-warm)   warm 640: 0.35-0.48 s       home 320: 0.55 s (640: 3-4 s)
// newton takes every n.
int max_segments(const std::string& backend, bool warm) {
  if (backend == "newton-dense") return warm ? 320 : 160;
  if (backend == "ceres") return warm ? 160 : 40;
  if (backend == "ceres-sparse") return warm ? 320 : 80;
  if (backend == "ceres-numeric") return warm ? 80 : 40;
  if (backend == "nlopt") return warm ? 80 : 40;
  if (backend == "nlopt-auglag") return warm ? 20 : 10;
  if (backend == "ipopt" || backend == "ipopt-warm") return warm ? 640 : 320;
  return 640;
}

// Rows forward/<backend>/<start>/<n> for every registry backend: the
// paper-like configurations (`ceres`: one cost function, DENSE_QR; `ipopt`:
// Ipopt's set-up for every solve) next to what an expert of each library
// would choose (`ceres-sparse`: limb and platform blocks,
// SPARSE_NORMAL_CHOLESKY; `ipopt-warm`: the set-up kept between solves,
// ReOptimizeTNLP, MUMPS' memory at 10 %).
int register_all() {
  for (const std::string& name : forward_backend_names())
    for (const bool warm : {true, false}) {
      auto* b = benchmark::RegisterBenchmark(("forward/" + name + "/" + (warm ? "warm" : "home")).c_str(),
                                             [name, warm](benchmark::State& s) { forward_solve(s, name, warm); });
      for (int n : {5, 10, 20, 40, 80, 160, 320, 640})
        if (n <= max_segments(name, warm)) b->Arg(n);
      b->Unit(benchmark::kMicrosecond);
    }
  return 0;
}
const int registered = register_all();

}  // namespace

BENCHMARK_MAIN();
