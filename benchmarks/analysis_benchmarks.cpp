// The stiffness, compliance and stability analysis against n (issue 11,
// item 2): the structured O(n) path (chain_hessian.hpp) for n = 20 ... 5120
// and the dense reference up to n = 320, at a bent loaded equilibrium of the
// default model; and a warm forward solve (newton, O(n)) plus the analysis
// at n = 5000. And the compliance Jacobian dC/dy of the stiffness
// objectives (compliance_sensitivity.hpp), structured and dense. And the
// Newton backends' energy descent (their saddle escape) from near the
// saddle of a buckled column, with its O(n) step and its dense reference.
// Counters: n, stable (0/1), structured (0/1: 0 = it fell back to dense),
// agrees (0/1: structured = dense within the tests' tolerances, where both
// ran; -1 where the dense one was not run).
#include <cmath>
#include <map>
#include <memory>
#include <stdexcept>

#include <benchmark/benchmark.h>

#include "energy_descent.hpp"  // solvers/newton
#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/compliance_sensitivity.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/state_conversion.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/registry.hpp"

namespace {

using namespace ppcm;

struct Fixture {
  std::shared_ptr<const Manipulator> manipulator;
  Inputs u;
  Wrench load;
  Eigen::VectorXd equilibrium, warm;
};

const Fixture& fixture(int n) {
  static std::map<int, Fixture> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  Fixture f;
  Model model = default_model();
  model.discretization.segments = n;
  f.manipulator = make_manipulator(model);
  f.u << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2;
  f.load = Wrench(1, -2, 0.05);
  const ForwardResult r = solve_forward(f.manipulator, f.u, f.load, {});
  if (!r.report.converged()) throw std::runtime_error("no reference equilibrium: " + r.report.message);
  f.equilibrium = r.state;
  f.warm = r.state;
  for (int i = 0; i < f.warm.size(); ++i) f.warm(i) += 1e-3 * (0.1 + std::abs(f.warm(i))) * std::sin(2.3 * i + 1.0);
  return cache.emplace(n, f).first->second;
}

bool same(const EquilibriumAnalysis& s, const EquilibriumAnalysis& d, double scale) {
  return s.stable == d.stable && std::abs(s.stability_margin - d.stability_margin) <= 1e-9 * (scale + std::abs(d.stability_margin)) &&
         (s.compliance - d.compliance).norm() <= 1e-8 * d.compliance.norm() &&
         s.stiffness.has_value() == d.stiffness.has_value();
}

void analysis(benchmark::State& state, AnalysisMethod method) {
  const int n = static_cast<int>(state.range(0));
  const Fixture& f = fixture(n);
  const ForwardEquilibrium problem(f.manipulator, f.u, f.load);
  EquilibriumAnalysis a;
  for (auto _ : state) {
    a = analyze_forward_state(problem, f.equilibrium, method);
    benchmark::DoNotOptimize(a.stability_margin);
  }
  state.counters["n"] = n;
  state.counters["stable"] = a.stable;
  state.counters["structured"] = a.structured;
  double agrees = -1;
  if (n <= 320) {
    const EquilibriumAnalysis s = analyze_forward_state(problem, f.equilibrium);
    const EquilibriumAnalysis d = analyze_forward_state(problem, f.equilibrium, AnalysisMethod::kDense);
    agrees = same(s, d, f.manipulator->chains[0].passive_stiffness.maxCoeff() * std::sqrt(double(n)));
  }
  state.counters["agrees"] = agrees;
}

void BM_AnalysisStructured(benchmark::State& state) { analysis(state, AnalysisMethod::kAutomatic); }
void BM_AnalysisDense(benchmark::State& state) { analysis(state, AnalysisMethod::kDense); }

void BM_ForwardWarmAndAnalysis(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Fixture& f = fixture(n);
  const ForwardEquilibrium problem(f.manipulator, f.u, f.load);
  auto backend = make_forward_backend("newton");
  Eigen::VectorXd x;
  SolveReport rep;
  EquilibriumAnalysis a;
  for (auto _ : state) {
    x = f.warm;
    rep = backend->solve(problem, &x);
    a = analyze_forward_state(problem, x);
    benchmark::DoNotOptimize(a.stability_margin);
  }
  state.counters["n"] = n;
  state.counters["converged"] = rep.converged();
  state.counters["stable"] = a.stable;
  state.counters["structured"] = a.structured;
}

// C and all of dC/dy (9 x (3n + 15)) at the equilibrium, through the
// inverse unknowns: what one least-squares Jacobian of target-stiffness costs.
void compliance(benchmark::State& state, AnalysisMethod method) {
  const int n = static_cast<int>(state.range(0));
  const Fixture& f = fixture(n);
  const ForwardEquilibrium forward(f.manipulator, f.u, f.load);
  const Pose pose = f.equilibrium.segment<3>(forward.layout().pose());
  const InverseEquilibrium inverse(f.manipulator, pose, f.load);
  const Eigen::VectorXd y = inverse.pack(f.u, f.equilibrium);
  Eigen::Matrix3d C;
  Eigen::MatrixXd D;
  bool ok = false, structured = false;
  for (auto _ : state) {
    ok = compliance_jacobian(inverse, y, &C, &D, method, &structured);
    benchmark::DoNotOptimize(D.data());
  }
  state.counters["n"] = n;
  state.counters["ok"] = ok;
  state.counters["structured"] = structured;
  double agrees = -1;
  if (n <= 320) {
    Eigen::Matrix3d Cd;
    Eigen::MatrixXd Dd;
    agrees = compliance_jacobian(inverse, y, &C, &D) &&
             compliance_jacobian(inverse, y, &Cd, &Dd, AnalysisMethod::kDense) &&
             (C - Cd).norm() <= 1e-7 * Cd.norm() && (D - Dd).norm() <= 1e-7 * Dd.norm();
  }
  state.counters["agrees"] = agrees;
}

void BM_ComplianceJacobianStructured(benchmark::State& state) { compliance(state, AnalysisMethod::kAutomatic); }
void BM_ComplianceJacobianDense(benchmark::State& state) { compliance(state, AnalysisMethod::kDense); }

// The default model at home under 15 N down (past the three strips' sway
// buckling load, 10.2 N) with its strips swayed by 2 mrad: a gradient and
// negative curvature, about 17 descent steps to the buckled minimum (as
// in test_newton.cpp).
struct Column {
  std::unique_ptr<ForwardEquilibrium> problem;
  Eigen::VectorXd near_saddle;
};
const Column& column(int n) {
  static std::map<int, Column> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  Model model = default_model();
  model.discretization.segments = n;
  const StraightConfiguration home = straight_configuration(model);
  Column c;
  c.problem = std::make_unique<ForwardEquilibrium>(model, home.inputs, Wrench(0, -15, 0));
  const int np = c.problem->layout().np;
  Eigen::VectorXd z = Eigen::VectorXd::Zero(3 * np + 3);
  z.tail<3>() = home.pose;
  for (int j = 0; j < kNumLimbs; ++j)
    for (int i = 0; i < np; ++i) z(j * np + i) = 2e-3 / np * std::cos(M_PI * (i + 0.5) / np);
  c.near_saddle = forward_state(*c.problem, z, Multipliers::Zero());
  return cache.emplace(n, std::move(c)).first->second;
}

void descent(benchmark::State& state, AnalysisMethod method) {
  const int n = static_cast<int>(state.range(0));
  const Column& c = column(n);
  Eigen::VectorXd x;
  EnergyDescentOutcome out;
  for (auto _ : state) {
    x = c.near_saddle;
    out = energy_descent(*c.problem, &x, 200, {}, method);
    benchmark::DoNotOptimize(x.data());
  }
  state.counters["n"] = n;
  state.counters["iterations"] = out.iterations;
  state.counters["reached_minimum"] = out.reached_minimum;
  state.counters["dense_steps"] = out.dense_steps;
  double agrees = -1;  // the same minimum's energy, as in the test
  if (n <= 160) {
    Eigen::VectorXd xs = c.near_saddle, xd = c.near_saddle;
    const double vs = energy_descent(*c.problem, &xs, 200).energy;
    const double vd = energy_descent(*c.problem, &xd, 200, {}, AnalysisMethod::kDense).energy;
    agrees = std::abs(vs - vd) <= 1e-12 * std::abs(vd);
  }
  state.counters["agrees"] = agrees;
}

void BM_EnergyDescentStructured(benchmark::State& state) { descent(state, AnalysisMethod::kAutomatic); }
void BM_EnergyDescentDense(benchmark::State& state) { descent(state, AnalysisMethod::kDense); }

void doublings(benchmark::internal::Benchmark* b, int last) {
  for (int n = 20; n <= last; n *= 2) b->Arg(n);
}
BENCHMARK(BM_AnalysisStructured)->Apply([](benchmark::internal::Benchmark* b) { doublings(b, 5120); })
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AnalysisDense)->Apply([](benchmark::internal::Benchmark* b) { doublings(b, 320); })
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ComplianceJacobianStructured)->Apply([](benchmark::internal::Benchmark* b) { doublings(b, 5120); })
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ComplianceJacobianDense)->Apply([](benchmark::internal::Benchmark* b) { doublings(b, 320); })
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ForwardWarmAndAnalysis)->Arg(5000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EnergyDescentStructured)->Apply([](benchmark::internal::Benchmark* b) { doublings(b, 5120); })
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EnergyDescentDense)->Apply([](benchmark::internal::Benchmark* b) { doublings(b, 160); })
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
