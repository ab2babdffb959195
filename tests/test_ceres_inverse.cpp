// The Ceres inverse backend (penalty form), through its own factory: round
// trips, agreement with the `newton` inverse backend on `nearest`, a local
// minimum of `min-energy` on the solution set, the input limits, honest
// failures.
#include <cmath>
#include <string>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "ceres_inverse.hpp"
#include "ppcm/core/configuration.hpp"
#include "ppcm/solvers/forward_backend.hpp"
#include "ppcm/solvers/forward_solve.hpp"
#include "ppcm/solvers/inverse_backend.hpp"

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

TEST(CeresInverse, NearestAgreesWithNewtonAndRoundTrips) {
  const Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  auto ceres = make_ceres_inverse_backend({});
  auto newton = make_inverse_backend("newton");
  for (const Pose& pose : kPoses) {
    InverseEquilibrium p(m, pose, Wrench::Zero());
    const Eigen::VectorXd start = feasible_start(p);
    Eigen::VectorXd yc = start, yn = start;
    const SolveReport rc = ceres->solve(p, nearest, &yc);
    const SolveReport rn = newton->solve(p, nearest, &yn);
    ASSERT_TRUE(rc.converged()) << pose.transpose() << ": " << rc.message;
    ASSERT_TRUE(rn.converged()) << rn.message;
    EXPECT_LE(rc.residual_inf, kTolerance);
    EXPECT_LE(residual_inf(p, yc), kTolerance);
    // Both stop on first-order optimality of their own kind (newton: tangent
    // step below 1e-7 in the W metric; ceres: unbalanced gradient below 1e-6
    // of |grad f|): measured 2e-9 to 3e-8 apart in the inputs (m, rad).
    EXPECT_LT((yc - yn).head<6>().lpNorm<Eigen::Infinity>(), 1e-6) << pose.transpose();
    double fc = 0, fn = 0;
    nearest.evaluate(p, yc, &fc, nullptr);
    nearest.evaluate(p, yn, &fn, nullptr);
    // The penalty leaves |r| ~ 1e-10, where f can be lower by ~ lambda . r
    // (|lambda|_inf up to 30 here): measured up to 2e-8 relative.
    EXPECT_NEAR(fc, fn, 1e-7 * fn);
    EXPECT_LT((round_trip(p, yc) - pose).lpNorm<Eigen::Infinity>(), 1e-8) << pose.transpose();
    EXPECT_EQ(rc.iterations, static_cast<int>(rc.history.size()));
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
  const SolveReport rc = make_ceres_inverse_backend({})->solve(p, nearest, &yc);
  ASSERT_TRUE(make_inverse_backend("newton")->solve(p, nearest, &yn).converged());
  ASSERT_TRUE(rc.converged()) << rc.message;
  EXPECT_LT((yc - yn).head<6>().lpNorm<Eigen::Infinity>(), 1e-6);
  EXPECT_LT((round_trip(p, yc) - pose).lpNorm<Eigen::Infinity>(), 1e-8);
}

TEST(CeresInverse, MinEnergyRoundTripsAtALocalMinimumOnTheSolutionSet) {
  const Model m = default_model();
  const auto energy = make_min_energy_objective();
  auto ceres = make_ceres_inverse_backend({});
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
    ASSERT_TRUE(make_ceres_inverse_backend({})->solve(p, nearest, &free_y).converged());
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
  const SolveReport r = make_ceres_inverse_backend({})->solve(p, nearest, &y);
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
  const SolveReport r = make_ceres_inverse_backend(o)->solve(p, nearest, &y);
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

TEST(CeresInverse, RefusesWhatItCannotWriteAsLeastSquares) {
  const Model m = default_model();
  const double l = characteristic_length(m);
  auto ceres = make_ceres_inverse_backend({});
  EXPECT_EQ(ceres->name(), "ceres");
  EXPECT_TRUE(ceres->supports(NearestObjective(straight_configuration(m).inputs, l)));
  EXPECT_TRUE(ceres->supports(*make_min_energy_objective()));
  const auto shape = make_target_stiffness_objective(Eigen::Matrix3d::Identity());
  const auto stiff = make_max_stiffness_objective(Eigen::Vector3d::UnitX(), l);
  EXPECT_FALSE(ceres->supports(*shape));
  EXPECT_FALSE(ceres->supports(*stiff));
  InverseEquilibrium p(m, kPoses[0], Wrench::Zero());
  Eigen::VectorXd y = guess_at(p);
  const SolveReport r = ceres->solve(p, *stiff, &y);
  EXPECT_EQ(r.status, SolveStatus::kInvalidOptions);
  EXPECT_NE(r.message.find("max-stiffness"), std::string::npos) << r.message;
}

TEST(CeresInverse, InvalidOptionsAreRefusedBeforeSolving) {
  const Model m = default_model();
  NearestObjective nearest(straight_configuration(m).inputs, characteristic_length(m));
  InverseEquilibrium p(m, kPoses[0], Wrench::Zero());
  Eigen::VectorXd y = guess_at(p);
  InverseBackendOptions o;
  o.constraint_tolerance = 0;
  EXPECT_EQ(make_ceres_inverse_backend(o)->solve(p, nearest, &y).status, SolveStatus::kInvalidOptions);
  Eigen::VectorXd short_y = y.head(10);
  EXPECT_EQ(make_ceres_inverse_backend({})->solve(p, nearest, &short_y).status, SolveStatus::kInvalidOptions);
  y(7) = NAN;
  EXPECT_EQ(make_ceres_inverse_backend({})->solve(p, nearest, &y).status, SolveStatus::kNumericalFailure);
}

}  // namespace
}  // namespace ppcm
