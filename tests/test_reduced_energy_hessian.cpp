// The reduced energy Hessian's structured counts, solves and lowest mode
// (reduced_energy_hessian.hpp) against the dense reduced Hessian Z^T H Z
// (Z from an SVD of the closure Jacobian, H the dense Lagrangian Hessian),
// at bent points and with straight strips (rank-2 limbs, locked platform
// directions). The energy descent's use of them is tested in
// test_newton.cpp.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "ppcm/core/configuration.hpp"
#include "ppcm/problems/chain_hessian.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/reduced_energy_hessian.hpp"
#include "energy_points.hpp"

namespace ppcm {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
// The structured quantities at (x, lambda) against the dense ones: counts at
// shifts between the lowest eigenvalues, solves at a definite and an
// indefinite shift, the smallest eigenvalue's bracket and mode. `nearby`:
// the structured problem is a perturbation of this relative size (nearly
// straight strips taken as straight), so counts are checked only in gaps
// far wider, solves to about that, and the mode not at all. Returns whether
// the mode was checked (the smallest eigenvalue separated).
bool expect_as_dense(const EnergyEquilibrium& e, const VectorXd& x, const Multipliers& lambda, double nearby = 0) {
  const DenseReduced dn = dense_reduced(e, x, lambda);
  EnergyData d = e.make_data();
  e.evaluate_constraints(x, nullptr, d);
  ReducedEnergyHessian R;
  EXPECT_TRUE(R.prepare(e, x, lambda, d));
  if (!R.prepare(e, x, lambda, d)) return false;
  const VectorXd& ev = dn.eigenvalues;
  const int m = static_cast<int>(ev.size());
  EXPECT_LE(ev.cwiseAbs().maxCoeff(), R.bound());
  // Shifts where the count is clear: the midpoint of a gap well above the
  // counts' resolution (1e-14 ||H|| against round-off in the pivots).
  std::vector<double> shifts = {ev(0) - 1.0};
  for (int k = 0; k + 1 < std::min(m, 6); ++k)
    if (ev(k + 1) - ev(k) > std::max(1e-6, 1e3 * nearby) * R.bound()) shifts.push_back(0.5 * (ev(k) + ev(k + 1)));
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0.0, 1.0);
  VectorXd r(x.size()), p;
  for (int i = 0; i < r.size(); ++i) r(i) = N(rng);
  for (const double s : shifts) {
    SCOPED_TRACE("shift " + std::to_string(s));
    EXPECT_TRUE(R.factor(s));
    if (!R.factor(s)) continue;
    EXPECT_EQ(R.count(), static_cast<int>((ev.array() < s).count()));
    R.solve(r, &p);
    const MatrixXd shifted = dn.H_reduced - s * MatrixXd::Identity(m, m);
    const VectorXd p_dense = dn.Z * shifted.partialPivLu().solve(dn.Z.transpose() * r);
    // Forward error ~ eps cond(K(s)): ||H|| over the distance from s to the
    // nearest eigenvalue, with room for the limbs' unpivoted LDL^T.
    const double distance = (ev.array() - s).abs().minCoeff();
    EXPECT_LE((p - p_dense).norm(), (1e-11 + 10 * nearby) * R.bound() / distance * p_dense.norm());
    // In the closure's null space, to the solve's own accuracy (a 1e-11
    // forward error above, times |A| |p|, with 10x room).
    EXPECT_LE((dn.A * p).norm(), (1e-10 + 10 * nearby) * dn.A.norm() * p.norm());
  }
  // The smallest eigenvalue and its mode, where it is separated.
  if (nearby == 0 && m >= 2 && ev(1) - ev(0) > 1e-3 * std::abs(ev(0)) + 1e-6 * R.bound()) {
    const double floor = 1e-14 * R.bound();
    double lo = 0, hi = 0, rayleigh = 0;
    const bool bracketed = R.bracket_smallest(0.5 * (ev(0) + ev(1)), 1e-3, floor, &lo, &hi);
    EXPECT_TRUE(bracketed);
    if (!bracketed) return false;
    EXPECT_LT(lo, ev(0));
    EXPECT_GE(hi, ev(0));
    EXPECT_LE(hi - lo, 1e-3 * std::abs(ev(0)) + floor);
    VectorXd v;
    EXPECT_TRUE(R.lowest_mode(lo, floor, &v, &rayleigh));
    // Inverse iteration stops once the Rayleigh quotient changes by 1e-8
    // relative; its error is quadratic in the vector's (so the vector is
    // within about 1e-4 of the mode, and 1 - |v . v0| about 1e-8 of it),
    // with room for the eigenvalue gap, which may be as small as 1e-3.
    EXPECT_NEAR(rayleigh, ev(0), 1e-8 * R.bound());
    EXPECT_GE(std::abs(v.dot(dn.modes.col(0))), 1 - 1e-6);
    // The same with nothing known of the eigenvalue (its own shifts), and
    // the same tolerances.
    double smallest = 0;
    EXPECT_TRUE(R.smallest_eigenpair(&v, &smallest));
    EXPECT_NEAR(smallest, ev(0), 1e-8 * R.bound());
    EXPECT_GE(std::abs(v.dot(dn.modes.col(0))), 1 - 1e-6);
    return true;
  }
  return false;
}

TEST(ReducedEnergyHessian, CountsSolvesAndLowestModeAsTheDenseReducedHessian) {
  int indefinite = 0, modes = 0;
  for (bool axial : {false, true})
    for (int n : {12, 30}) {
      Model m = default_model();
      m.discretization = {n, axial};
      const EnergyEquilibrium e(m, Inputs::Zero(), Wrench::Zero());
      for (double force : {0.5, 3.0, 30.0})
        for (int seed : {1, 2}) {
          SCOPED_TRACE("axial " + std::to_string(axial) + " n " + std::to_string(n) + " force " +
                       std::to_string(force) + " seed " + std::to_string(seed));
          const BentPoint b = bent_point(e, 0.3, force, seed);
          modes += expect_as_dense(e, b.x, b.lambda);
          indefinite += dense_reduced(e, b.x, b.lambda).eigenvalues(0) < 0;
        }
    }
  EXPECT_GT(indefinite, 0);  // negative curvature, as at a saddle, is covered
  EXPECT_GT(modes, 10);      // of the 24 points, most with a separated lowest mode
}

// Straight inextensible strips: rank-2 limbs whose rigid direction locks
// the platform (at home, parallel strips: the locked rows are dependent).
TEST(ReducedEnergyHessian, StraightStripsAsTheDenseReducedHessian) {
  for (int n : {10, 40}) {
    Model m = default_model();
    m.discretization = {n, false};
    const StraightConfiguration home = straight_configuration(m);
    for (bool turned : {false, true}) {
      Inputs u = home.inputs;
      if (turned) u(1) += 0.3, u(3) -= 0.2, u(5) += 0.5;
      const EnergyEquilibrium e(m, u, Wrench::Zero());
      const int np = e.layout().np;
      for (int straight = 1; straight < 8; ++straight)  // bit j: limb j straight
        for (double force : {0.0, 3.0}) {
          SCOPED_TRACE("n " + std::to_string(n) + " turned " + std::to_string(turned) + " straight limbs " +
                       std::to_string(straight) + " force " + std::to_string(force));
          VectorXd x = VectorXd::Zero(e.layout().size());
          x.tail<3>() = home.pose;
          for (int j = 0; j < kNumLimbs; ++j)
            if (!(straight >> j & 1))
              for (int i = 0; i < np; ++i) x(j * np + i) = 0.4 / np * std::sin(3.0 * (i + 0.5) / np + j);
          Multipliers lambda;
          for (int i = 0; i < 9; ++i) lambda(i) = force * std::sin(2.1 * i + straight) * (i % 3 == 2 ? 0.1 : 1.0);
          expect_as_dense(e, x, lambda);
        }
    }
  }
}

// Nearly straight strips (bent by 1e-6 rad in all: sigma_3 / sigma_1 of
// their closure about 1e-7, below the analysis' 1e-6) are taken as
// straight: a problem within about that ratio of the real one.
TEST(ReducedEnergyHessian, NearlyStraightStripsAsANearbyProblem) {
  Model m = default_model();
  m.discretization = {30, false};
  const StraightConfiguration home = straight_configuration(m);
  Inputs u = home.inputs;
  u(1) += 0.3, u(3) -= 0.2, u(5) += 0.5;
  const EnergyEquilibrium e(m, u, Wrench::Zero());
  const int np = e.layout().np;
  for (double force : {0.0, 3.0}) {
    SCOPED_TRACE("force " + std::to_string(force));
    VectorXd x = VectorXd::Zero(e.layout().size());
    x.tail<3>() = home.pose;
    for (int j = 0; j < kNumLimbs; ++j)
      for (int i = 0; i < np; ++i) x(j * np + i) = (j == 1 ? 1e-6 : 0.4) / np * std::sin(3.0 * (i + 0.5) / np + j);
    EnergyData d = e.make_data();
    e.evaluate_constraints(x, nullptr, d);
    Eigen::Matrix3d U;
    ASSERT_EQ(structured_rank(d.A_theta[1], &U), 0);  // the analysis' dense case
    Multipliers lambda;
    for (int i = 0; i < 9; ++i) lambda(i) = force * std::sin(2.1 * i) * (i % 3 == 2 ? 0.1 : 1.0);
    expect_as_dense(e, x, lambda, 1e-6);
  }
}

// Nearly straight and nearly parallel (all three, at home): taken as
// straight their locked rows would depend on each other and the closure
// lose a rank it has, so prepare() leaves them to the dense step.
TEST(ReducedEnergyHessian, RefusesNearlyParallelNearlyStraightStrips) {
  Model m = default_model();
  m.discretization = {30, false};
  const StraightConfiguration home = straight_configuration(m);
  const EnergyEquilibrium e(m, home.inputs, Wrench::Zero());
  const int np = e.layout().np;
  for (double bend : {0.0, 1e-7}) {
    VectorXd x = VectorXd::Zero(e.layout().size());
    x.tail<3>() = home.pose;
    for (int j = 0; j < kNumLimbs; ++j)
      for (int i = 0; i < np; ++i) x(j * np + i) = bend / np * std::sin(3.0 * (i + 0.5) / np + j);
    EnergyData d = e.make_data();
    e.evaluate_constraints(x, nullptr, d);
    Multipliers lambda = Multipliers::Zero();
    ReducedEnergyHessian R;
    // Exactly straight: the real closure loses that rank too (a self-stress).
    EXPECT_EQ(R.prepare(e, x, lambda, d), bend == 0.0) << "bend " << bend;
  }
}

}  // namespace
}  // namespace ppcm
