// The Ceres inverse backend (penalty form), through the registry: round
// trips, agreement with the `newton` inverse backend on `nearest`, a local
// minimum of `min-energy` on the solution set, the input limits, the
// stiffness objectives through their least-squares forms in agreement with
// `ipopt`, honest failures.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "ppcm/solvers/registry.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/inverse_backend.hpp"
#include "ppcm/solvers/inverse_solve.hpp"
#include "ppcm/problems/compliance_sensitivity.hpp"

namespace ppcm {
namespace {

constexpr double kTolerance = 1e-9;  // InverseBackendOptions' default criterion on |r|_inf

const std::vector<Pose> kPoses = {Pose(0.01, 0.24, 0.05), Pose(-0.02, 0.235, -0.1), Pose(0.03, 0.22, 0.2)};

double residual_inf(const InverseEquilibrium& p, const Eigen::VectorXd& y) {
  ForwardData d = p.make_data();
  Eigen::VectorXd r;
  return p.evaluate(y, &r, nullptr, d) ? r.lpNorm<Eigen::Infinity>() : INFINITY;
}

// Beam-theory strip shapes at the home inputs and the pose: not an equilibrium.
Eigen::VectorXd guess_at(const InverseEquilibrium& p) {
  const Inputs home = straight_configuration(p.model()).inputs;
  return p.pack(home, guess_state(p.forward_at(home), p.pose()));
}

// `newton`'s restoration from y: feasible, nearest to y's inputs.
Eigen::VectorXd restored(const InverseEquilibrium& p, Eigen::VectorXd y) {
  InverseBackendOptions o;
  o.stop_when_feasible = true;
  const SolveReport r = make_inverse_backend("newton", o)
                            ->solve(p, NearestObjective(p.inputs_of(y), characteristic_length(p.model())), &y);
  EXPECT_TRUE(r.converged()) << r.message;
  return y;
}

// A feasible, not optimal start at the pose.
Eigen::VectorXd feasible_start(const InverseEquilibrium& p) { return restored(p, guess_at(p)); }

// The inputs found, solved forward by `newton` from the returned state to
// 1e-13 (so that it does iterate: the inverse state meets 1e-9 only). The
// pose then moves by at most |J^-1| |r| ~ 1e2 * 1e-10 = 1e-8.
Pose round_trip(const InverseEquilibrium& p, const Eigen::VectorXd& y) {
  ForwardEquilibrium forward(p.model(), p.inputs_of(y), p.load());
  Eigen::VectorXd x = p.forward_state_of(y);
  ForwardBackendOptions o;
  o.residual_tolerance = 1e-13;
  const SolveReport r = make_forward_backend("newton", o)->solve(forward, &x);
  EXPECT_TRUE(r.converged()) << r.message;
  return x.tail<3>();
}

// Ceres' penalty form started at yn, a `newton` optimum, must stay there:
// both stop on first-order optimality of their own kind (newton: a tangent
// step below 1e-10 or one whose gain is within f's round-off; ceres: an
// unbalanced gradient below 1e-6 of |grad f|), measured up to 1e-7 apart in
// the inputs (m, rad). The penalty leaves |r| ~ 1e-10, where f can be
// lower by ~ lambda . r (|lambda|_inf up to 30 here): up to 2e-8 relative.
// And yn must round-trip.
void expect_ceres_stays_at(const InverseEquilibrium& p, const NearestObjective& nearest, const Eigen::VectorXd& yn) {
  Eigen::VectorXd yc = yn;
  const SolveReport rc = make_inverse_backend("ceres", InverseBackendOptions{})->solve(p, nearest, &yc);
  ASSERT_TRUE(rc.converged()) << rc.message;
  EXPECT_LT((yc - yn).head<6>().lpNorm<Eigen::Infinity>(), 1e-6);
  double fc = 0, fn = 0;
  nearest.evaluate(p, yc, &fc, nullptr);
  nearest.evaluate(p, yn, &fn, nullptr);
  EXPECT_NEAR(fc, fn, 1e-7 * fn);
  EXPECT_LE(residual_inf(p, yn), kTolerance);
  EXPECT_LT((round_trip(p, yn) - p.pose()).lpNorm<Eigen::Infinity>(), 1e-8);
}

TEST(CeresInverse, NearestAgreesWithNewtonAndRoundTrips) {
  // From the same feasible start the two may end in different local optima
  // of `nearest` (newton's quasi-Newton steps are longer than ceres' early
  // ones: measured, newton ends lower at two of these poses). So ceres is
  // checked on its own from the start, and newton's optimum is checked by
  // ceres started there: it must stay, a local minimum to both.
  const Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  auto ceres = make_inverse_backend("ceres", InverseBackendOptions{});
  auto newton = make_inverse_backend("newton");
  for (const Pose& pose : kPoses) {
    SCOPED_TRACE(testing::Message() << "pose " << pose.transpose());
    InverseEquilibrium p(m, pose, Wrench::Zero());
    const Eigen::VectorXd start = feasible_start(p);
    Eigen::VectorXd yc = start, yn = start;
    const SolveReport rc = ceres->solve(p, nearest, &yc);
    const SolveReport rn = newton->solve(p, nearest, &yn);
    ASSERT_TRUE(rc.converged()) << rc.message;
    ASSERT_TRUE(rn.converged()) << rn.message;
    EXPECT_LE(rc.residual_inf, kTolerance);
    EXPECT_LE(residual_inf(p, yc), kTolerance);
    EXPECT_LT((round_trip(p, yc) - pose).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_EQ(rc.iterations, static_cast<int>(rc.history.size()));
    expect_ceres_stays_at(p, nearest, yn);
  }
}

TEST(CeresInverse, ConfirmsNewtonsOptimumWhereGaussNewtonCrawled) {
  // At this pose the first optimum is unstable, with large multipliers:
  // Gauss-Newton's whole steps (without the curvature of the solution set)
  // overshot there and the solve ended with "no decrease of the objective"
  // at a refused tangent step of 2.7e-7. With the curvature learnt it
  // converges, and the search for a stable optimum follows. Ceres, started
  // at the optimum returned, must stay at it.
  const Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  const Pose pose(-0.04, 0.22, 0.3);
  InverseSolveOptions o;
  o.solver = "newton";
  const InverseResult rn = solve_inverse(m, pose, Wrench::Zero(), nearest, o);
  ASSERT_TRUE(rn.report.converged()) << rn.report.message;
  InverseEquilibrium p(m, pose, Wrench::Zero());
  expect_ceres_stays_at(p, nearest, rn.y);
}

TEST(CeresInverse, ConfirmsNewtonsOptimumFromAFarFeasibleStart) {
  // The beam-theory guess restored at these poses has revolute inputs of
  // 1 to 1.4 rad, far from the reference: the Gauss-Newton form (no
  // curvature learnt) ran out of its 500 iterations from there (f ~ 1.4
  // and 2.2 left). With the curvature learnt: 57 and 31 iterations,
  // measured; 200 leaves room for round-off to change the path.
  const Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  InverseBackendOptions o;
  o.max_iterations = 200;
  auto newton = make_inverse_backend("newton", o);
  for (const Pose& pose : {Pose(0.0, 0.2, -0.1), Pose(0.01, 0.22, 0.1)}) {
    SCOPED_TRACE(testing::Message() << "pose " << pose.transpose());
    InverseEquilibrium p(m, pose, Wrench::Zero());
    Eigen::VectorXd yn = feasible_start(p);
    const SolveReport rn = newton->solve(p, nearest, &yn);
    ASSERT_TRUE(rn.converged()) << rn.message;
    expect_ceres_stays_at(p, nearest, yn);
  }
}

TEST(CeresInverse, NearestFromAnInfeasibleStart) {
  // From the beam-theory guess itself (|r| ~ 1e-1), which the backend
  // projects onto R = 0 first: the same optimum as newton's from the guess
  // restored by newton.
  const Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  const Pose pose = kPoses[1];
  InverseEquilibrium p(m, pose, Wrench::Zero());
  Eigen::VectorXd yc = guess_at(p), yn = feasible_start(p);
  ASSERT_GT(residual_inf(p, yc), 1e-3);
  const SolveReport rc = make_inverse_backend("ceres", InverseBackendOptions{})->solve(p, nearest, &yc);
  ASSERT_TRUE(make_inverse_backend("newton")->solve(p, nearest, &yn).converged());
  ASSERT_TRUE(rc.converged()) << rc.message;
  EXPECT_LT((yc - yn).head<6>().lpNorm<Eigen::Infinity>(), 1e-6);
  EXPECT_LT((round_trip(p, yc) - pose).lpNorm<Eigen::Infinity>(), 1e-8);
}

TEST(CeresInverse, MinEnergyRoundTripsAtALocalMinimumOnTheSolutionSet) {
  const Model m = default_model();
  const auto energy = make_min_energy_objective();
  auto ceres = make_inverse_backend("ceres", InverseBackendOptions{});
  for (const Pose& pose : kPoses) {
    InverseEquilibrium p(m, pose, Wrench::Zero());
    const Eigen::VectorXd start = feasible_start(p);
    Eigen::VectorXd y = start;
    const SolveReport r = ceres->solve(p, *energy, &y);
    ASSERT_TRUE(r.converged()) << pose.transpose() << ": " << r.message;
    EXPECT_LE(residual_inf(p, y), kTolerance);
    EXPECT_LT((round_trip(p, y) - pose).lpNorm<Eigen::Infinity>(), 1e-8) << pose.transpose();

    double f = 0, f_start = 0;
    Eigen::VectorXd g;
    energy->evaluate(p, start, &f_start, nullptr);
    energy->evaluate(p, y, &f, &g);
    EXPECT_LT(f, f_start);
    // First order, computed here independently of the backend: grad f has
    // no component along the solution set's tangent (the Jacobian's kernel,
    // 3-dimensional: the redundancy). Relative to |Z^T| |g|: 1e-6.
    ForwardData d = p.make_data();
    Eigen::VectorXd c;
    Eigen::MatrixXd J;
    ASSERT_TRUE(p.evaluate(y, &c, &J, d));
    const Eigen::MatrixXd Z = Eigen::FullPivLU<Eigen::MatrixXd>(J).kernel();
    ASSERT_EQ(Z.cols(), 3);
    for (int k = 0; k < 3; ++k) {
      const Eigen::VectorXd z = Z.col(k).normalized();
      EXPECT_LT(std::abs(z.dot(g)), 1e-6 * g.norm()) << pose.transpose();
      // A minimum, not just a stationary point: feasible neighbours along
      // each tangent direction (restored onto R = 0) have no less energy.
      for (double t : {-1e-3, 1e-3}) {
        double ft = 0;
        energy->evaluate(p, restored(p, y + t * z), &ft, nullptr);
        EXPECT_GE(ft, f * (1 - 1e-12)) << pose.transpose() << ", direction " << k << ", t = " << t;
      }
    }
  }
}

TEST(CeresInverse, HoldsAnActiveInputLimit) {
  // The free nearest optimum, then a prismatic limit just inside its
  // largest |q_j|: the bounded optimum sits on that limit, costs more, and
  // still round-trips.
  Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  const Pose pose = kPoses[2];
  Eigen::VectorXd free_y, y;
  double f_free = 0;
  {
    InverseEquilibrium p(m, pose, Wrench::Zero());
    free_y = feasible_start(p);
    ASSERT_TRUE(make_inverse_backend("ceres", InverseBackendOptions{})->solve(p, nearest, &free_y).converged());
    nearest.evaluate(p, free_y, &f_free, nullptr);
  }
  int limb = 0;
  for (int j = 1; j < kNumLimbs; ++j)
    if (std::abs(free_y(2 * j)) > std::abs(free_y(2 * limb))) limb = j;
  const double q = free_y(2 * limb);
  const double limit = 0.9 * std::abs(q);
  m.prismatic_limits = {-limit, limit};
  InverseEquilibrium p(m, pose, Wrench::Zero());
  y = free_y;  // outside the new limit: the backend clamps it
  const SolveReport r = make_inverse_backend("ceres", InverseBackendOptions{})->solve(p, nearest, &y);
  ASSERT_TRUE(r.converged()) << r.message;
  EXPECT_EQ(y(2 * limb), std::copysign(limit, q));
  EXPECT_NO_THROW(check_inputs(m, p.inputs_of(y)));
  double f = 0;
  nearest.evaluate(p, y, &f, nullptr);
  EXPECT_GT(f, f_free);
  EXPECT_LT((round_trip(p, y) - pose).lpNorm<Eigen::Infinity>(), 1e-8);
}

TEST(CeresInverse, IterationLimitIsAFailureThatKeepsTheFeasibleStart) {
  const Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  InverseEquilibrium p(m, kPoses[0], Wrench::Zero());
  const Eigen::VectorXd start = feasible_start(p);
  Eigen::VectorXd y = start;
  InverseBackendOptions o;
  o.max_iterations = 1;
  const SolveReport r = make_inverse_backend("ceres", InverseBackendOptions(o))->solve(p, nearest, &y);
  EXPECT_FALSE(r.converged());
  EXPECT_EQ(r.status, SolveStatus::kIterationLimit) << r.message;
  EXPECT_NE(r.message.find("iteration limit"), std::string::npos) << r.message;
  // The one penalty iteration leaves |r| above the tolerance: the projection onto R = 0 ran.
  EXPECT_NE(r.message.find("projecting onto R = 0"), std::string::npos) << r.message;
  // One iteration improves nothing to optimality; what comes back is a
  // feasible point, no worse than the start.
  EXPECT_LE(residual_inf(p, y), kTolerance);
  EXPECT_LE(r.residual_inf, kTolerance);
  double f = 0, f_start = 0;
  nearest.evaluate(p, y, &f, nullptr);
  nearest.evaluate(p, start, &f_start, nullptr);
  EXPECT_LE(f, f_start);
}

// An objective with no least-squares form (its value is nearest's).
class WithoutLeastSquares final : public InverseObjective {
 public:
  explicit WithoutLeastSquares(const Model& m) : nearest_(straight_configuration(m).inputs, characteristic_length(m)) {}
  std::string name() const override { return "plain"; }
  bool evaluate(const InverseEquilibrium& p, const Eigen::VectorXd& y, double* v, Eigen::VectorXd* g) const override {
    return nearest_.evaluate(p, y, v, g);
  }

 private:
  NearestObjective nearest_;
};

TEST(CeresInverse, TakesEveryObjectiveWithALeastSquaresForm) {
  const Model m = default_model();
  const double l = characteristic_length(m);
  auto ceres = make_inverse_backend("ceres", InverseBackendOptions{});
  EXPECT_EQ(ceres->name(), "ceres");
  EXPECT_TRUE(ceres->supports(NearestObjective(straight_configuration(m).inputs, l)));
  EXPECT_TRUE(ceres->supports(*make_min_energy_objective()));
  EXPECT_TRUE(ceres->supports(*make_target_stiffness_objective(Eigen::Matrix3d::Identity())));
  EXPECT_TRUE(ceres->supports(*make_max_stiffness_objective(Eigen::Vector3d::UnitX(), l)));
  const WithoutLeastSquares plain(m);
  EXPECT_FALSE(ceres->supports(plain));
  InverseEquilibrium p(m, kPoses[0], Wrench::Zero());
  Eigen::VectorXd y = guess_at(p);
  const SolveReport r = ceres->solve(p, plain, &y);
  EXPECT_EQ(r.status, SolveStatus::kInvalidOptions);
  EXPECT_NE(r.message.find("plain"), std::string::npos) << r.message;
}

// The stiffness objectives from the same feasible start by `ceres` and by
// `ipopt`: both converged (the same verdict, InverseProgram::judge), Ceres'
// point feasible, at the same local optimum. Ceres ends with |R| ~ 1e-10,
// where f can differ from its value on R = 0 by ~ lambda . R, and on its
// penalty's own test (1e-6 of |grad f|); along a flat direction of the
// optimum the inputs are only first-order in what is left of the gradient.
// Measured: objectives 9e-8 relative apart (7e-15 absolute at an attained
// target), inputs 1.3e-7 (target-stiffness) and 2.1e-6 (max-stiffness)
// apart (m, rad). Asked: 1e-6 relative plus 1e-12 absolute, 1e-5. The
// worst are recorded as properties; iterations and times of both are
// printed ("[ measured ]"), not asserted.
constexpr double kObjectiveTolerance = 1e-6, kZeroObjective = 1e-12, kInputTolerance = 1e-5;
struct Agreement {
  double relative = 0;  // objective, where the optimum is not 0
  double absolute = 0;  // objective, where it is (an attained target)
  double inputs = 0;
};
std::string sci(double v) {
  char s[32];
  std::snprintf(s, sizeof s, "%.2e", v);
  return s;
}
void expect_same_optimum(const InverseEquilibrium& p, const InverseObjective& objective, const Eigen::VectorXd& start,
                         int ceres_iterations, Agreement* worst) {
  SCOPED_TRACE(objective.name());
  InverseBackendOptions o;
  o.max_iterations = ceres_iterations;
  Eigen::VectorXd yc = start, yi = start;
  const SolveReport rc = make_inverse_backend("ceres", o)->solve(p, objective, &yc);
  const SolveReport ri = make_inverse_backend("ipopt")->solve(p, objective, &yi);
  ASSERT_TRUE(rc.converged()) << rc.message;
  ASSERT_TRUE(ri.converged()) << ri.message;
  EXPECT_LE(residual_inf(p, yc), kTolerance);
  double fc = 0, fi = 0, f0 = 0;
  ASSERT_TRUE(objective.evaluate(p, yc, &fc, nullptr));
  ASSERT_TRUE(objective.evaluate(p, yi, &fi, nullptr));
  ASSERT_TRUE(objective.evaluate(p, start, &f0, nullptr));
  EXPECT_LT(fc, f0);
  EXPECT_NEAR(fc, fi, kObjectiveTolerance * fi + kZeroObjective);
  const double du = (yc - yi).head<6>().lpNorm<Eigen::Infinity>();
  EXPECT_LT(du, kInputTolerance);
  EXPECT_LT((round_trip(p, yc) - p.pose()).lpNorm<Eigen::Infinity>(), 1e-8);
  const double df = std::abs(fc - fi);
  if (fi > 1e-8) worst->relative = std::max(worst->relative, df / fi);
  else worst->absolute = std::max(worst->absolute, df);
  worst->inputs = std::max(worst->inputs, du);
  std::printf("[ measured ] %s at (%g, %g, %g): ceres %d iterations %.3f s, ipopt %d iterations %.3f s; "
              "f %.6g / %.6g, inputs %.1e apart\n",
              objective.name().c_str(), p.pose()(0), p.pose()(1), p.pose()(2), rc.iterations, rc.time_s, ri.iterations,
              ri.time_s, fc, fi, du);
}
void record(const Agreement& worst) {
  ::testing::Test::RecordProperty("objective_relative_difference", sci(worst.relative));
  ::testing::Test::RecordProperty("objective_difference_at_zero", sci(worst.absolute));
  ::testing::Test::RecordProperty("inputs_difference", sci(worst.inputs));
}

Eigen::Matrix3d stiffness_at(const InverseEquilibrium& p, const Eigen::VectorXd& y) {
  Eigen::Matrix3d C;
  EXPECT_TRUE(compliance_sensitivity(p, y, &C, nullptr, nullptr));
  return C.inverse();
}

// Two targets per pose. Attainable: the stiffness of the equilibrium at the
// same pose with the inputs moved a little (~0.03 m/rad), a zero-residual
// least-squares problem, where Gauss-Newton converges fast (measured 5-7
// Ceres iterations, ~0.012 s; Ipopt 14-21, 0.011-0.025 s). 1.3 times the
// start's stiffness (as in test_ipopt_inverse.cpp), not attainable exactly
// (f ~ 0.03 at the optimum): the Gauss-Newton model lacks the residuals'
// curvature and Ceres converges linearly (measured 75-77 iterations, 0.1 s;
// Ipopt 23-27, 0.02-0.03 s). At kPoses[0] that target has several local
// minima and the two paths end in different ones (measured: Ceres 0.0363,
// Ipopt 0.0499, projected gradients 7e-9 and 2e-8), so it is not compared
// there.
TEST(CeresInverse, TargetStiffnessAgreesWithIpopt) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "compared with ipopt (PPCM_WITH_IPOPT=OFF)";
  const Model m = default_model();
  Agreement worst;
  for (std::size_t k = 0; k < kPoses.size(); ++k) {
    SCOPED_TRACE(::testing::Message() << "pose " << kPoses[k].transpose());
    InverseEquilibrium p(m, kPoses[k], Wrench::Zero());
    const Eigen::VectorXd start = feasible_start(p);
    Eigen::VectorXd y_t = start;
    y_t.head<6>() += (Inputs() << 0.003, 0.03, -0.002, 0.02, 0.002, -0.03).finished();
    y_t = restored(p, y_t);
    expect_same_optimum(p, *make_target_stiffness_objective(stiffness_at(p, y_t)), start, 500, &worst);
    if (k > 0) expect_same_optimum(p, *make_target_stiffness_objective(1.3 * stiffness_at(p, start)), start, 500, &worst);
  }
  record(worst);
}

// max-stiffness along x: f = e^T C e stays far from 0 (three residuals on
// the three-dimensional redundancy), and the Gauss-Newton model lacks their
// curvature and the constraints': Ceres' penalty zig-zags along the curved
// valley of its first stage (measured 350-368 iterations, 0.43-0.51 s;
// Ipopt 27-36, 0.022-0.025 s), close to the default budget of 500, so the
// test gives it 1000. At kPoses[0] (and its mirror image (-0.01, 0.24,
// -0.05)) the two end in different local minima (measured: Ceres 7.47e-4
// after ~2700 iterations near the start, Ipopt 2.39e-4 with inputs 0.83 rad
// away), so that pose is not compared; a third pose stands in for it.
TEST(CeresInverse, MaxStiffnessAgreesWithIpopt) {
  if (!has_inverse_backend("ipopt")) GTEST_SKIP() << "compared with ipopt (PPCM_WITH_IPOPT=OFF)";
  const Model m = default_model();
  const double l = characteristic_length(m);
  Agreement worst;
  for (const Pose& pose : {kPoses[1], kPoses[2], Pose(0.02, 0.23, 0.1)}) {
    SCOPED_TRACE(::testing::Message() << "pose " << pose.transpose());
    InverseEquilibrium p(m, pose, Wrench::Zero());
    expect_same_optimum(p, *make_max_stiffness_objective(Eigen::Vector3d::UnitX(), l), feasible_start(p), 1000, &worst);
  }
  record(worst);
}

TEST(CeresInverse, InvalidOptionsAreRefusedBeforeSolving) {
  const Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  InverseEquilibrium p(m, kPoses[0], Wrench::Zero());
  Eigen::VectorXd y = guess_at(p);
  InverseBackendOptions o;
  o.constraint_tolerance = 0;
  EXPECT_EQ(make_inverse_backend("ceres", InverseBackendOptions(o))->solve(p, nearest, &y).status, SolveStatus::kInvalidOptions);
  Eigen::VectorXd short_y = y.head(10);
  EXPECT_EQ(make_inverse_backend("ceres", InverseBackendOptions{})->solve(p, nearest, &short_y).status, SolveStatus::kInvalidOptions);
  y(7) = NAN;
  EXPECT_EQ(make_inverse_backend("ceres", InverseBackendOptions{})->solve(p, nearest, &y).status, SolveStatus::kNumericalFailure);
}

}  // namespace
}  // namespace ppcm
