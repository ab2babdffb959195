// One generic test, "backend X solves problem P" (after ensmallen): every
// forward backend of the registry, on a set of configurations, reaches the
// equilibrium of the reference `newton-dense`, and reports failure as failure.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm {
namespace {

struct Configuration {
  std::string name;
  Inputs u;
  Wrench load;
  bool axial;
};

std::vector<Configuration> configurations() {
  auto in = [](double a, double b, double c, double d, double e, double f) {
    Inputs u;
    u << a, b, c, d, e, f;
    return u;
  };
  return {
      {"bent", in(-0.10, 0.5, -0.01, 0.2, 0.07, 0.1), Wrench::Zero(), false},
      {"loaded", in(-0.06, 0.3, 0.0, 0.1, 0.05, -0.2), Wrench(1, -2, 0.05), false},
      {"crossed_order_3_1_2", in(0.01, -0.2, 0.06, 0.3, -0.05, -0.1), Wrench(0.5, 0.5, 0), false},
      {"axial_loaded", in(-0.06, 0.3, 0.0, 0.1, 0.05, -0.2), Wrench(1, -2, 0.05), true},
  };
}

class BackendSolves : public ::testing::TestWithParam<std::tuple<std::string, Configuration>> {};

TEST_P(BackendSolves, TheEquilibriumOfTheReference) {
  const auto& [backend_name, c] = GetParam();
  Model m = default_model();
  m.discretization.axial_compliance = c.axial;
  ForwardSolveOptions ref_opt;
  ref_opt.solver = "newton-dense";
  const ForwardResult ref = solve_forward(m, c.u, c.load, ref_opt);
  ASSERT_TRUE(ref.report.converged()) << ref.report.message;

  // Start 1 % away from the equilibrium in every unknown.
  ForwardEquilibrium p(m, c.u, c.load);
  Eigen::VectorXd x = ref.state;
  for (int i = 0; i < x.size(); ++i) x(i) += 0.01 * (0.1 + std::abs(x(i))) * std::sin(2.3 * i + 1.0);
  const SolveReport rep = make_forward_backend(backend_name)->solve(p, &x);
  ASSERT_TRUE(rep.converged()) << backend_name << ": " << rep.message;
  EXPECT_EQ(rep.solver, backend_name);
  // Both states have forward residuals below 1e-8 (the loosest backend
  // criterion); near a regular equilibrium the state error is the residual
  // times |J^-1|, a few hundred here: 1e-6 on the pose (m, rad) and 1e-5 N on
  // the wrenches leave a margin of ten.
  const ForwardLayout& L = p.layout();
  EXPECT_LT((x.segment<3>(L.pose()) - ref.state.segment<3>(L.pose())).lpNorm<Eigen::Infinity>(), 1e-6);
  EXPECT_LT((x.segment<9>(L.wrench(0)) - ref.state.segment<9>(L.wrench(0))).lpNorm<Eigen::Infinity>(), 1e-5);
}

TEST_P(BackendSolves, AndReportsAnIterationLimitAsFailure) {
  const auto& [backend_name, c] = GetParam();
  Model m = default_model();
  m.discretization.axial_compliance = c.axial;
  ForwardEquilibrium p(m, c.u, c.load);
  ForwardBackendOptions o;
  o.max_iterations = 1;
  // The straight state at a far pose: no backend gets there in one iteration.
  Eigen::VectorXd x = p.straight_state(Pose(0.05, 0.2, 0.3));
  const SolveReport rep = make_forward_backend(backend_name, o)->solve(p, &x);
  EXPECT_FALSE(rep.converged()) << backend_name;
  EXPECT_FALSE(rep.message.empty()) << backend_name;
}

std::string param_name(const ::testing::TestParamInfo<BackendSolves::ParamType>& info) {
  std::string n = std::get<0>(info.param) + "_" + std::get<1>(info.param).name;
  for (char& ch : n)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return n;
}

INSTANTIATE_TEST_SUITE_P(AllBackends, BackendSolves,
                         ::testing::Combine(::testing::ValuesIn(forward_backend_names()),
                                            ::testing::ValuesIn(configurations())),
                         param_name);

}  // namespace
}  // namespace ppcm
