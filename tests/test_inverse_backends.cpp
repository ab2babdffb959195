// One generic test, "inverse backend X solves objective P" (after
// ensmallen): every inverse backend of the registry, on every objective it
// says it supports, from the same feasible start at two poses, ends at a
// feasible point within the limits that is no worse than the start, and on
// the objectives with one basin near the start (nearest, min-energy, a
// target stiffness attainable near the start) at the optimum the reference
// `ipopt` reaches. Backends that do not support an objective must refuse it
// through the registry, not fail inside.
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/inverse_program.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/solvers/registry.hpp"

namespace ppcm {
namespace {

const std::vector<Pose> kPoses = {Pose(0.01, 0.24, 0.05), Pose(-0.02, 0.235, -0.1)};

struct Start {
  Model model = default_model();
  Pose pose;
  Eigen::VectorXd y;
  Eigen::Matrix3d nearby_stiffness;  // K of another stable actuation of the pose, near y
};

// Inputs 0.05 away from u in every component (q in m, psi in rad).
Inputs offset(const Eigen::VectorXd& y) { return y.head<6>() + Inputs::Constant(0.05); }

// A feasible, stable start: the pose tracked from home with Gauss-Newton;
// and the stiffness of the actuation nearest to inputs offset from it, which
// is attainable by construction.
Start feasible_start(const Pose& pose) {
  Start s;
  s.pose = pose;
  InverseSolveOptions o;
  o.solver = "newton";
  const auto home = make_objective("nearest", s.model, {straight_configuration(s.model).inputs, {}, 0.01, {}});
  const InverseResult r = solve_inverse(s.model, pose, Wrench::Zero(), *home, o);
  EXPECT_TRUE(r.report.converged()) << r.report.message;
  s.y = r.y;
  const auto away = make_objective("nearest", s.model, {offset(s.y), {}, 0.01, {}});
  o.start_inputs = Inputs(s.y.head<6>());
  const InverseResult other = solve_inverse(s.model, pose, Wrench::Zero(), *away, o);
  EXPECT_TRUE(other.report.converged() && other.equilibrium.analysis.stiffness) << other.report.message;
  s.nearby_stiffness = *other.equilibrium.analysis.stiffness;
  return s;
}

// The objective by name, with arguments built from the start: nearest to
// the offset inputs; the nearby attainable stiffness; stiffness along x.
std::unique_ptr<InverseObjective> objective_for(const std::string& name, const Start& s) {
  ObjectiveArguments a;
  if (name == "nearest") a.reference = offset(s.y);
  if (name == "target-stiffness") a.target = s.nearby_stiffness;
  if (name == "max-stiffness") a.direction = Eigen::Vector3d::UnitX();
  return make_objective(name, s.model, a);
}

double value_at(const InverseObjective& f, const InverseEquilibrium& p, const Eigen::VectorXd& y) {
  double v = HUGE_VAL;
  EXPECT_TRUE(f.evaluate(p, y, &v, nullptr));
  return v;
}

class InverseBackendSolves : public ::testing::TestWithParam<std::tuple<std::string, std::string>> {};

TEST_P(InverseBackendSolves, EveryObjectiveItSupports) {
  const auto& [backend, objective_name] = GetParam();
  int checked = 0;
  for (const Pose& pose : kPoses) {
    SCOPED_TRACE(::testing::Message() << "pose " << pose.transpose());
    const Start s = feasible_start(pose);
    const auto objective = objective_for(objective_name, s);
    const InverseEquilibrium problem(s.model, pose, Wrench::Zero());
    const InverseBackendEntry& entry = inverse_backend(backend);
    auto solver = make_inverse_backend(backend);
    ASSERT_EQ(entry.supports(*objective), solver->supports(*objective));
    if (!solver->supports(*objective)) {
      Eigen::VectorXd y = s.y;
      EXPECT_EQ(solver->solve(problem, *objective, &y).status, SolveStatus::kInvalidOptions) << backend;
      ++checked;
      continue;
    }
    Eigen::VectorXd y = s.y;
    const SolveReport rep = solver->solve(problem, *objective, &y);
    // SLSQP's stationarity floor on max-stiffness is 1e-6..3e-5 relative
    // (README, "Known limitations"), at the shared verdict's 1e-5: it may
    // end kNoProgress there, with the best feasible point it met.
    const bool known_floor = backend == "nlopt" && objective_name == "max-stiffness";
    if (known_floor && rep.status == SolveStatus::kNoProgress)
      EXPECT_NE(rep.message.find("not stationary"), std::string::npos) << rep.message;
    else
      ASSERT_TRUE(rep.converged()) << backend << " on " << objective_name << ": " << rep.message;
    EXPECT_EQ(rep.solver, backend);
    // Judged here without the backends' shared verdict: the forward residual
    // at the pose, the limits, and no increase over the start.
    ForwardData data = problem.make_data();
    Eigen::VectorXd r;
    ASSERT_TRUE(problem.evaluate(y, &r, nullptr, data));
    EXPECT_LE(r.lpNorm<Eigen::Infinity>(), entry.defaults.constraint_tolerance);
    EXPECT_NO_THROW(check_inputs(s.model, y.head<6>()));
    const double f = value_at(*objective, problem, y), f0 = value_at(*objective, problem, s.y);
    EXPECT_LE(f, f0 + 1e-12 * std::abs(f0));
    if (objective_name == "max-stiffness") {
      ++checked;
      continue;  // several local optima: each backend may end in another one
    }
    // One basin near the start: the reference's optimum. Values agree to
    // 1e-6 relative (+1e-10 where the optimum is 0): every backend's
    // stationarity test is relative 1e-5 in the gradient, and the value
    // error is second order in the distance to the optimum. A global
    // strategy may find a lower optimum elsewhere: no worse, then.
    if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "needs ipopt, the reference optimum (PPCM_WITH_IPOPT=OFF)";
    Eigen::VectorXd y_ref = s.y;
    ASSERT_TRUE(make_inverse_backend("ipopt")->solve(problem, *objective, &y_ref).converged());
    const double f_ref = value_at(*objective, problem, y_ref);
    const double tol = 1e-6 * std::abs(f_ref) + 1e-10;
    if (backend == "nlopt-global") EXPECT_LE(f, f_ref + tol);
    else EXPECT_NEAR(f, f_ref, tol) << backend;
    if (objective_name == "target-stiffness") {
      EXPECT_TRUE(objective->met(f, nullptr)) << f;
    }
    ++checked;
  }
  EXPECT_EQ(checked, static_cast<int>(kPoses.size()));
}

std::string param_name(const ::testing::TestParamInfo<InverseBackendSolves::ParamType>& info) {
  std::string n = std::get<0>(info.param) + "_" + std::get<1>(info.param);
  for (char& ch : n)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return n;
}

INSTANTIATE_TEST_SUITE_P(AllInverseBackends, InverseBackendSolves,
                         ::testing::Combine(::testing::ValuesIn(inverse_backend_names()),
                                            ::testing::ValuesIn(objective_names())),
                         param_name);


// An optimum on two limits: `nearest` to inputs with q1 near its lower
// limit, at a low pose, holds q1 at its lower and q3 at its upper limit (the
// unconstrained optimum has q1 = -0.22 m). ipopt ends such an optimum just
// inside the limits (about 6e-11 m here), where a verdict that counted a
// limit active only to round-off called it not stationary (no_progress).
// Within kActiveLimitDistance it is a minimum, and it is the one SLSQP,
// which ends on the limits, finds.
TEST(InverseVerdict, AnOptimumEndedJustInsideTwoLimitsIsAMinimum) {
  for (const char* backend : {"ipopt", "nlopt"}) {
    if (!has_inverse_backend(backend)) GTEST_SKIP() << "needs " << backend;
  }
  const Model model = default_model();
  Inputs reference;
  reference << -0.19, 0, 0, 0, 0.05, 0;
  const auto objective = make_objective("nearest", model, {reference, {}, 0.01, {}});
  std::vector<Inputs> found;
  for (const char* backend : {"ipopt", "nlopt"}) {
    InverseSolveOptions o;
    o.solver = backend;
    o.start_inputs = reference;
    o.search = InverseSearch::kLocal;
    const InverseResult r = solve_inverse(model, Pose(0, 0.15, 0), Wrench::Zero(), *objective, o);
    ASSERT_TRUE(r.report.converged()) << backend << ": " << r.report.message;
    if (std::string(backend) == "ipopt") {
      EXPECT_NE(r.report.message.find("2 input(s) at a limit"), std::string::npos) << r.report.message;
      // The case in point: strictly inside, beyond the old round-off rule.
      EXPECT_GT(r.inputs(0) - model.prismatic_limits.min, 1e-12 * (1 + std::abs(model.prismatic_limits.min)));
    }
    // On the limits to the active distance in z (q scaled by l = 0.25 m).
    EXPECT_NEAR(r.inputs(0), model.prismatic_limits.min, kActiveLimitDistance * 0.25) << backend;
    EXPECT_NEAR(r.inputs(4), model.prismatic_limits.max, kActiveLimitDistance * 0.25) << backend;
    found.push_back(r.inputs);
  }
  // SLSQP's and ipopt's optima agree to their stationarity tolerances.
  EXPECT_LT((found[0] - found[1]).lpNorm<Eigen::Infinity>(), 1e-6) << found[0].transpose() << "\n"
                                                                     << found[1].transpose();
}

}  // namespace
}  // namespace ppcm
