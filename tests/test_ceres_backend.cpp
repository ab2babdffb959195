// The Ceres backends (`ceres`, `ceres-numeric`, and `ceres-sparse`, the
// expert's set-up) against the reference `newton-dense`: same equilibrium
// from the same starts, honest failures; and `ceres-sparse` against `ceres`.
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "test_equilibria.hpp"

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm {
namespace {

constexpr double kTolerance = 1e-10;  // ForwardBackendOptions' default criterion on |r|_inf

// A bent, loaded configuration: all strips tilted, platform pushed down and
// sideways and twisted, well away from the singular straight configuration.
Inputs bent_inputs() {
  Inputs u;
  u << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2;
  return u;
}
const Wrench kLoad(1.0, -2.0, 0.05);

Model model_with(int segments, bool axial) {
  Model m = default_model();
  m.discretization.segments = segments;
  m.discretization.axial_compliance = axial;
  return m;
}

// The equilibrium newton-dense reaches by continuation from the straight configuration.
Eigen::VectorXd reference_equilibrium(const Model& m) {
  ForwardSolveOptions o;
  o.solver = "newton-dense";
  const ForwardResult ref = solve_forward(m, bent_inputs(), kLoad, o);
  EXPECT_TRUE(ref.report.converged()) << ref.report.message;
  return ref.state;
}

// A nearby start: revolute joints off by up to 0.02 rad, wrenches by up to
// 0.1 N (N m), the pose by up to 2 mm and 0.02 rad. Axial joints are left
// alone: they stretch by micrometres, a millimetre there is no nearby state.
Eigen::VectorXd perturbed(const ForwardEquilibrium& p, const Eigen::VectorXd& x) {
  const ForwardLayout& L = p.layout();
  const Discretization& d = p.model().discretization;
  Eigen::VectorXd y = x;
  for (int j = 0; j < kNumLimbs; ++j) {
    for (int i = 0; i < d.segments; ++i) y(L.theta(j) + passive_revolute_index(d, i)) += 0.02 * std::sin(1.0 + i + 7 * j);
    for (int k = 0; k < 3; ++k) y(L.wrench(j) + k) += 0.1 * std::cos(1.0 + k + 3 * j);
  }
  y.segment<3>(L.pose()) += Eigen::Vector3d(0.002, -0.0015, 0.02);
  return y;
}

// First-order bound on how far apart two states can be whose residuals are
// r_a and r_b: |x_a - x_b|_inf <= |J^-1|_inf (|r_a|_inf + |r_b|_inf), doubled
// for the neglected second-order terms. A different equilibrium would be
// millimetres and tenths of newtons away, orders of magnitude beyond it.
double agreement_bound(const ForwardEquilibrium& p, const Eigen::VectorXd& x, double residuals_inf) {
  ForwardData data = p.make_data();
  Eigen::VectorXd r;
  Eigen::MatrixXd J;
  EXPECT_TRUE(p.evaluate(x, &r, &J, data));
  const double inverse_norm = J.inverse().cwiseAbs().rowwise().sum().maxCoeff();
  return 2.0 * inverse_norm * residuals_inf;
}

double residual_inf(const ForwardEquilibrium& p, const Eigen::VectorXd& x) {
  ForwardData data = p.make_data();
  Eigen::VectorXd r;
  EXPECT_TRUE(p.evaluate(x, &r, nullptr, data));
  return r.lpNorm<Eigen::Infinity>();
}

enum class Start { kPerturbed, kArcGuess };

class CeresAgainstNewton : public ::testing::TestWithParam<std::tuple<std::string, bool, Start>> {};

TEST_P(CeresAgainstNewton, ReachesTheNewtonEquilibrium) {
  const auto& [solver, axial, start] = GetParam();
  const Model m = model_with(20, axial);
  const Eigen::VectorXd ref = reference_equilibrium(m);
  ASSERT_GT(ref.size(), 0);
  const ForwardEquilibrium p(m, bent_inputs(), kLoad);
  const Eigen::VectorXd x0 = start == Start::kPerturbed ? perturbed(p, ref) : guess_state(p, ref.tail<3>());

  Eigen::VectorXd x_newton = x0, x = x0;
  const SolveReport newton = make_forward_backend("newton-dense")->solve(p, &x_newton);
  ASSERT_TRUE(newton.converged()) << newton.message;
  const SolveReport rep = make_forward_backend(solver)->solve(p, &x);
  ASSERT_TRUE(rep.converged()) << rep.message;

  EXPECT_EQ(rep.solver, solver);
  EXPECT_LE(rep.residual_inf, kTolerance);
  EXPECT_DOUBLE_EQ(rep.residual_inf, residual_inf(p, x));  // the report tells the truth about x
  EXPECT_GT(rep.time_s, 0.0);
  ASSERT_EQ(static_cast<int>(rep.history.size()), rep.iterations);
  EXPECT_DOUBLE_EQ(rep.history.back().residual_inf, rep.residual_inf);
  // From a nearby start, Levenberg-Marquardt with small damping takes
  // Newton's steps: quadratic convergence, a couple of iterations at most
  // more than Newton itself.
  if (start == Start::kPerturbed) {
    EXPECT_LE(rep.iterations, newton.iterations + 2);
  }

  const double bound = agreement_bound(p, x_newton, rep.residual_inf + newton.residual_inf);
  const ForwardLayout& L = p.layout();
  EXPECT_LT((x.segment<3>(L.pose()) - x_newton.segment<3>(L.pose())).lpNorm<Eigen::Infinity>(), bound);
  EXPECT_LT((x.segment<9>(L.wrench(0)) - x_newton.segment<9>(L.wrench(0))).lpNorm<Eigen::Infinity>(), bound);
  EXPECT_LT((x - x_newton).lpNorm<Eigen::Infinity>(), bound);
  // Both are the continuation's equilibrium, not another one.
  EXPECT_LT((x - ref).lpNorm<Eigen::Infinity>(), agreement_bound(p, ref, rep.residual_inf + residual_inf(p, ref)));
}

INSTANTIATE_TEST_SUITE_P(
    BentLoaded, CeresAgainstNewton,
    ::testing::Combine(::testing::Values("ceres", "ceres-numeric", "ceres-sparse"), ::testing::Bool(),
                       ::testing::Values(Start::kPerturbed, Start::kArcGuess)),
    [](const auto& info) {
      const std::string& name = std::get<0>(info.param);
      return std::string(name == "ceres" ? "Analytic" : name == "ceres-sparse" ? "Sparse" : "Numeric") +
             (std::get<1>(info.param) ? "_Axial" : "_Inextensible") +
             (std::get<2>(info.param) == Start::kPerturbed ? "_Perturbed" : "_ArcGuess");
    });

class CeresBackend : public ::testing::TestWithParam<std::string> {};

TEST_P(CeresBackend, ContinuationReachesTheNewtonEquilibrium) {
  const Model m = model_with(20, false);
  const Eigen::VectorXd ref = reference_equilibrium(m);
  ForwardSolveOptions o;
  o.solver = GetParam();
  const ForwardResult r = solve_forward(m, bent_inputs(), kLoad, o);
  ASSERT_TRUE(r.report.converged()) << r.report.message;
  EXPECT_EQ(r.report.solver, GetParam());
  EXPECT_TRUE(r.analysis.stable);
  EXPECT_GT(r.continuation_steps, 0);
  const ForwardEquilibrium p(m, bent_inputs(), kLoad);
  EXPECT_LE(residual_inf(p, r.state), kTolerance);
  EXPECT_LT((r.state - ref).lpNorm<Eigen::Infinity>(),
            agreement_bound(p, ref, residual_inf(p, r.state) + residual_inf(p, ref)));
}

TEST_P(CeresBackend, IterationLimitFromAFarStartIsNoAnswer) {
  const Model m = model_with(20, false);
  const ForwardEquilibrium p(m, bent_inputs(), kLoad);
  // Arcs towards a pose 10 cm off and a quarter turn away: far from the equilibrium.
  Eigen::VectorXd x = guess_state(p, Pose(0.1, 0.15, 1.5));
  ForwardBackendOptions o;
  o.max_iterations = 5;
  const SolveReport rep = make_forward_backend(GetParam(), o)->solve(p, &x);
  EXPECT_FALSE(rep.converged());
  EXPECT_EQ(rep.status, SolveStatus::kIterationLimit) << rep.message;
  EXPECT_LE(rep.iterations, 5);
  EXPECT_GT(rep.residual_inf, kTolerance);
  EXPECT_FALSE(rep.message.empty());
}

TEST_P(CeresBackend, NoEquilibriumIsReportedAsSuch) {
  // Strips of 0.1 m on bases 0.4 m apart, tilted outward: the clamps of
  // limbs 1 and 3 are 0.08 m apart, so the two inextensible strips would
  // have to span at least 0.32 m > 2 L. No equilibrium exists.
  Model m = model_with(20, false);
  for (auto& s : m.strips) s.length = 0.1;
  Inputs u;
  u << -0.2, 0.3, 0.0, 0.0, 0.2, -0.3;
  const ForwardEquilibrium p(m, u, Wrench::Zero());
  Eigen::VectorXd x = guess_state(p, Pose(0.0, 0.05, 0.0));
  const SolveReport rep = make_forward_backend(GetParam())->solve(p, &x);
  EXPECT_FALSE(rep.converged());
  EXPECT_TRUE(rep.status == SolveStatus::kNoProgress || rep.status == SolveStatus::kIterationLimit) << rep.message;
  EXPECT_GT(rep.residual_inf, kTolerance);
  EXPECT_FALSE(rep.message.empty());
}

TEST_P(CeresBackend, StartAtAnEquilibriumTakesNoIteration) {
  const Model m = model_with(20, false);
  Eigen::VectorXd x = reference_equilibrium(m);
  const Eigen::VectorXd x0 = x;
  const ForwardEquilibrium p(m, bent_inputs(), kLoad);
  const SolveReport rep = make_forward_backend(GetParam())->solve(p, &x);
  ASSERT_TRUE(rep.converged()) << rep.message;
  EXPECT_EQ(rep.iterations, 0);
  EXPECT_TRUE(rep.history.empty());
  EXPECT_TRUE(x == x0);
}

TEST_P(CeresBackend, NonFiniteStartIsANumericalFailure) {
  const Model m = model_with(20, false);
  const ForwardEquilibrium p(m, bent_inputs(), kLoad);
  Eigen::VectorXd x = guess_state(p, Pose(0.0, 0.24, 0.0));
  x(p.layout().wrench(1)) = std::nan("");
  const SolveReport rep = make_forward_backend(GetParam())->solve(p, &x);
  EXPECT_EQ(rep.status, SolveStatus::kNumericalFailure) << rep.message;
  EXPECT_FALSE(rep.message.empty());
}

TEST_P(CeresBackend, RefusesInvalidOptions) {
  const Model m = model_with(20, false);
  const ForwardEquilibrium p(m, bent_inputs(), kLoad);
  Eigen::VectorXd x = guess_state(p, Pose(0.0, 0.24, 0.0));
  ForwardBackendOptions o;
  o.max_iterations = 0;
  EXPECT_EQ(make_forward_backend(GetParam(), o)->solve(p, &x).status, SolveStatus::kInvalidOptions);
  o = {};
  o.residual_tolerance = 0.0;
  EXPECT_EQ(make_forward_backend(GetParam(), o)->solve(p, &x).status, SolveStatus::kInvalidOptions);
  Eigen::VectorXd wrong_size(5);
  const SolveReport rep = make_forward_backend(GetParam())->solve(p, &wrong_size);
  EXPECT_EQ(rep.status, SolveStatus::kInvalidOptions);
  EXPECT_FALSE(rep.message.empty());
}

INSTANTIATE_TEST_SUITE_P(All, CeresBackend, ::testing::Values("ceres", "ceres-numeric", "ceres-sparse"),
                         [](const auto& info) {
                           return info.param == "ceres" ? "Analytic" : info.param == "ceres-sparse" ? "Sparse" : "Numeric";
                         });

// ---------------------------------------------------------------------------
// `ceres-sparse` (limb and platform residual blocks, SPARSE_NORMAL_CHOLESKY,
// the Problem kept) against the paper-like `ceres` (one cost function, DENSE_QR): the
// same Levenberg-Marquardt on the same residual, so the same equilibrium.

using Equilibrium = test::InputsAndLoad;
std::vector<Equilibrium> equilibria() { return test::three_bent_equilibria(); }

// Both stop at |r|_inf <= 1e-10. The pose moves with the residual through
// the pose rows of J^-1, whose inf-norm is below 10 at these equilibria
// (measured at n = 10 and 20): two answers within 1e-10 of a root lie
// within 2e-9 of each other in the pose; 1e-8 leaves a factor 5. Another
// equilibrium would be millimetres away.
constexpr double kPoseAgreement = 1e-8;

class CeresSparseAgainstCeres : public ::testing::TestWithParam<std::tuple<int, Start>> {};

TEST_P(CeresSparseAgainstCeres, ReachesTheSameEquilibrium) {
  const auto& [segments, start] = GetParam();
  const Model m = model_with(segments, false);
  // One expert backend for all the equilibria: its kept Problem is re-used.
  const auto expert = make_forward_backend("ceres-sparse");
  for (const Equilibrium& e : equilibria()) {
    const ForwardResult ref = solve_forward(m, e.u, e.load, {});
    ASSERT_TRUE(ref.report.converged()) << ref.report.message;
    const ForwardEquilibrium p(m, e.u, e.load);
    const Eigen::VectorXd x0 = start == Start::kPerturbed ? perturbed(p, ref.state) : guess_state(p, ref.state.tail<3>());
    Eigen::VectorXd x_paper = x0, x = x0;
    const SolveReport paper = make_forward_backend("ceres")->solve(p, &x_paper);
    ASSERT_TRUE(paper.converged()) << paper.message;
    const SolveReport rep = expert->solve(p, &x);
    ASSERT_TRUE(rep.converged()) << rep.message;
    EXPECT_EQ(rep.solver, "ceres-sparse");
    EXPECT_LE(rep.residual_inf, kTolerance);
    EXPECT_DOUBLE_EQ(rep.residual_inf, residual_inf(p, x));
    ASSERT_EQ(static_cast<int>(rep.history.size()), rep.iterations);
    const ForwardLayout& L = p.layout();
    EXPECT_LT((x.segment<3>(L.pose()) - x_paper.segment<3>(L.pose())).lpNorm<Eigen::Infinity>(), kPoseAgreement);
    EXPECT_LT((x.segment<3>(L.pose()) - ref.state.segment<3>(L.pose())).lpNorm<Eigen::Infinity>(), kPoseAgreement);
    // The same damped Gauss-Newton steps, solved another way: the iterations
    // may differ only where roundoff tips a trust-region decision.
    EXPECT_LE(std::abs(rep.iterations - paper.iterations), 2) << rep.iterations << " against " << paper.iterations;
  }
}

INSTANTIATE_TEST_SUITE_P(Equilibria, CeresSparseAgainstCeres,
                         ::testing::Combine(::testing::Values(10, 20),
                                            ::testing::Values(Start::kPerturbed, Start::kArcGuess)),
                         [](const auto& info) {
                           return "n" + std::to_string(std::get<0>(info.param)) +
                                  (std::get<1>(info.param) == Start::kPerturbed ? "_Perturbed" : "_ArcGuess");
                         });

// The kept Problem is rebuilt when the size changes and otherwise only
// takes the new start: a sequence of solves of several sizes gives what a
// fresh backend gives for each (the same arithmetic from the same start).
TEST(CeresSparse, AKeptBackendAnswersAsAFreshOne) {
  const auto kept = make_forward_backend("ceres-sparse");
  const std::vector<Equilibrium> cases = equilibria();
  int k = 0;
  for (const int segments : {10, 20, 10, 20}) {
    const Equilibrium& e = cases[k++ % cases.size()];
    const Model m = model_with(segments, false);
    const ForwardEquilibrium p(m, e.u, e.load);
    const ForwardResult ref = solve_forward(m, e.u, e.load, {});
    ASSERT_TRUE(ref.report.converged()) << ref.report.message;
    Eigen::VectorXd x_kept = guess_state(p, ref.state.tail<3>()), x_fresh = x_kept;
    const SolveReport a = kept->solve(p, &x_kept);
    const SolveReport b = make_forward_backend("ceres-sparse")->solve(p, &x_fresh);
    ASSERT_TRUE(a.converged()) << a.message;
    ASSERT_TRUE(b.converged()) << b.message;
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_LT((x_kept - x_fresh).lpNorm<Eigen::Infinity>(), 1e-12);
  }
}

}  // namespace
}  // namespace ppcm
