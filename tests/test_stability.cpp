// Stability judged without equilibrium_analysis: the potential energy is
// restricted to the closure manifold (each point projected back onto c = 0
// by Newton on the constraint normals), and its Hessian there is taken by
// second differences of the energy alone. No multipliers, no Lagrangian
// Hessian, no energy gradient enter it. Then:
//   - the sign of its smallest eigenvalue on an orthonormal tangent basis
//     decides stability, and must agree with `stable` and the margin's sign;
//   - the margin itself is defined (equilibrium_analysis.hpp) as the smallest
//     eigenvalue among the tip-held limb blocks (an orthonormal basis of the
//     tangent vectors with the pose fixed) and the Schur complement on the
//     platform coordinates (x, y, phi). The same two pieces, computed from
//     the finite-difference Hessian in such a basis, must give its value;
//   - home under a growing compressive load loses stability at the sway
//     buckling load of three fixed-guided strips, 3 pi^2 EI / L^2.
#include <cmath>
#include <iomanip>
#include <iostream>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/state_conversion.hpp"
#include "ppcm/solvers/modes.hpp"

namespace ppcm {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// The energy on the closure manifold near an equilibrium x0, in the chart
// x(t) = x0 + B t + N s(t): N spans the constraint normals at x0 and s(t)
// solves c(x(t)) = 0. At a constrained stationary point the Hessian of
// V(x(t)) at t = 0 is B^T (Hess V - lambda . Hess c) B: the reduced Hessian
// of docs/model.md §7 in the basis B.
class EnergyOnManifold {
 public:
  EnergyOnManifold(const EnergyEquilibrium& problem, const VectorXd& x0)
      : problem_(problem), x0_(x0), data_(problem.make_data()) {
    const MatrixXd A = constraint_jacobian(x0);
    Eigen::JacobiSVD<MatrixXd> svd(A, Eigen::ComputeFullV);
    smallest_singular_value_ = svd.singularValues()(EnergyLayout::kNumConstraints - 1);
    normals_ = svd.matrixV().leftCols(EnergyLayout::kNumConstraints);
  }

  double smallest_constraint_singular_value() const { return smallest_singular_value_; }

  // Tangent vectors that do not move the platform (orthonormal), and for
  // each platform coordinate k the least-norm tangent vector with dpose = e_k.
  void split_tangents(MatrixXd* pose_held, MatrixXd* pose_unit) const {
    const int N = static_cast<int>(x0_.size());
    MatrixXd M = MatrixXd::Zero(EnergyLayout::kNumConstraints + 3, N);
    M.topRows(EnergyLayout::kNumConstraints) = normals_.transpose();
    M.bottomRightCorner(3, 3).setIdentity();
    Eigen::JacobiSVD<MatrixXd> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
    *pose_held = svd.matrixV().rightCols(N - M.rows());
    MatrixXd rhs = MatrixXd::Zero(M.rows(), 3);
    rhs.bottomRows(3).setIdentity();
    *pose_unit = svd.solve(rhs);
  }

  double energy_at(const MatrixXd& B, const VectorXd& t) {
    const VectorXd y = x0_ + B * t;
    VectorXd s = VectorXd::Zero(EnergyLayout::kNumConstraints), c;
    for (int it = 0; it < 30; ++it) {
      const VectorXd x = y + normals_ * s;
      EXPECT_TRUE(problem_.evaluate_constraints(x, &c, data_));
      if (c.lpNorm<Eigen::Infinity>() < 1e-15) break;
      MatrixXd A;
      problem_.constraint_jacobian(data_, &A);
      s -= (A * normals_).partialPivLu().solve(c);
    }
    EXPECT_LT(c.lpNorm<Eigen::Infinity>(), 1e-14) << "projection onto the closure manifold";
    return problem_.energy(y + normals_ * s);
  }

  // Second differences of V(x(t)) along each column of B, Richardson-
  // extrapolated from steps h and h/2 (truncation O(h^4)). The steps are
  // taken along unit directions: the columns' lengths differ by 1e2.
  MatrixXd hessian(const MatrixXd& B, double h) {
    const VectorXd lengths = B.colwise().norm().transpose();
    const MatrixXd unit = B * lengths.cwiseInverse().asDiagonal();
    const MatrixXd G = (4 * second_differences(unit, h / 2) - second_differences(unit, h)) / 3;
    return lengths.asDiagonal() * G * lengths.asDiagonal();
  }

 private:
  MatrixXd second_differences(const MatrixXd& B, double h) {
    const int k = static_cast<int>(B.cols());
    MatrixXd H(k, k);
    const VectorXd zero = VectorXd::Zero(k);
    const double f0 = energy_at(B, zero);
    auto f = [&](int i, double a, int j, double b) {
      VectorXd t = zero;
      t(i) += a;
      t(j) += b;
      return energy_at(B, t);
    };
    for (int i = 0; i < k; ++i) {
      H(i, i) = (f(i, h, i, 0) - 2 * f0 + f(i, -h, i, 0)) / (h * h);
      for (int j = 0; j < i; ++j)
        H(i, j) = H(j, i) = (f(i, h, j, h) - f(i, h, j, -h) - f(i, -h, j, h) + f(i, -h, j, -h)) / (4 * h * h);
    }
    return H;
  }

  MatrixXd constraint_jacobian(const VectorXd& x) {
    VectorXd c;
    problem_.evaluate_constraints(x, &c, data_);
    MatrixXd A;
    problem_.constraint_jacobian(data_, &A);
    return A;
  }

  const EnergyEquilibrium& problem_;
  VectorXd x0_;
  EnergyData data_;
  MatrixXd normals_;
  double smallest_singular_value_ = 0;
};

double smallest_eigenvalue(const MatrixXd& H) {
  return Eigen::SelfAdjointEigenSolver<MatrixXd>(0.5 * (H + H.transpose())).eigenvalues()(0);
}

struct IndependentVerdict {
  double lowest_reduced_eigenvalue = 0;  // orthonormal tangent basis
  double margin = 0;                     // min(limb blocks, platform Schur complement)
};

// Steps 1e-4 and 5e-5 (rad or m along a unit tangent): round-off
// 4 eps |V| / h^2 (|V| < 2 J) and the projection's |c| <= 1e-15 times the
// tip wrenches, / h^2, stay below 1e-6; without the extrapolation the
// axial springs' h^2 term (EA/l ~ 4e7 N/m times the manifold's curvature)
// would leave 3e-4 of the straight column's margin.
constexpr double kStep = 1e-4;

IndependentVerdict judge_by_finite_differences(const EnergyEquilibrium& problem, const VectorXd& x) {
  EnergyOnManifold chart(problem, x);
  // Independent closure constraints (rank 9): the chart is well defined.
  EXPECT_GT(chart.smallest_constraint_singular_value(), 1e-6);
  IndependentVerdict v;
  MatrixXd held, unit;
  chart.split_tangents(&held, &unit);
  MatrixXd B(held.rows(), held.cols() + 3);
  B << held, unit;
  const MatrixXd G = chart.hessian(B, kStep);
  const int nz = static_cast<int>(held.cols());
  const MatrixXd Gzz = G.topLeftCorner(nz, nz), Gzw = G.topRightCorner(nz, 3), Gww = G.bottomRightCorner(3, 3);
  const MatrixXd S = Gww - Gzw.transpose() * Gzz.partialPivLu().solve(Gzw);
  v.margin = std::min(smallest_eigenvalue(Gzz), smallest_eigenvalue(S));
  // The same quadratic form on an orthonormal basis of span(B): B = Q R.
  Eigen::HouseholderQR<MatrixXd> qr(B);
  const MatrixXd R = qr.matrixQR().topRows(B.cols()).triangularView<Eigen::Upper>();
  const MatrixXd Rinv = R.inverse();
  const MatrixXd H = Rinv.transpose() * G * Rinv;
  v.lowest_reduced_eigenvalue = smallest_eigenvalue(H);
  return v;
}

// Both verdicts at one forward state.
void expect_agreement(const ForwardEquilibrium& fwd, const VectorXd& state,
                                    const EquilibriumAnalysis& analysis, const std::string& name) {
  SCOPED_TRACE(name);
  const EnergyEquilibrium energy(fwd.manipulator(), fwd.inputs(), fwd.load());
  const IndependentVerdict v = judge_by_finite_differences(energy, energy_variables(fwd, state));
  std::cout << std::setprecision(10) << "[stability] " << name << ": margin " << analysis.stability_margin
            << ", by differences " << v.margin << "; smallest reduced eigenvalue " << v.lowest_reduced_eigenvalue
            << "\n";
  // The differences' error on these eigenvalues is ~1e-6 relative (measured
  // 5e-8..6e-7 against the analytic values): 1e-5 of the value leaves a
  // margin of 10, and 1e-3 decides a sign.
  EXPECT_GT(std::abs(v.lowest_reduced_eigenvalue), 1e-3);
  EXPECT_EQ(analysis.stable, v.lowest_reduced_eigenvalue > 0);
  EXPECT_EQ(analysis.stability_margin > 0, v.lowest_reduced_eigenvalue > 0);
  // The margin's value, where the definitions coincide: the same blocks.
  EXPECT_NEAR(analysis.stability_margin, v.margin, 1e-5 * std::abs(v.margin));
  // Where stable, each of the margin's pieces is a Rayleigh quotient of the
  // reduced form over vectors at least unit long, so the margin bounds the
  // smallest eigenvalue from above (Cauchy interlacing).
  if (v.lowest_reduced_eigenvalue > 0) {
    EXPECT_LE(v.lowest_reduced_eigenvalue, analysis.stability_margin * (1 + 1e-5));
  }
}

Inputs make_inputs(std::initializer_list<double> v) {
  Inputs u;
  int i = 0;
  for (double x : v) u(i++) = x;
  return u;
}

TEST(Stability, MarginAgreesWithTheEnergysHessianOnTheClosureManifold) {
  // Two mirror-image stable modes and two unstable mirror pairs (README,
  // "Working modes") at inputs symmetric about the y axis; n = 20.
  const auto manipulator = make_manipulator(default_model());
  const Inputs u = make_inputs({-0.04, -0.3, 0.0, 0.0, 0.04, 0.3});
  const ModesResult r = find_modes(manipulator, u, Wrench::Zero(), ModesOptions{});
  ASSERT_TRUE(r.found()) << r.message;
  const ForwardEquilibrium fwd(manipulator, u, Wrench::Zero());
  int stable = 0, unstable = 0;
  for (std::size_t i = 0; i < r.modes.size(); ++i) {
    const ForwardResult& m = r.modes[i];
    expect_agreement(fwd, m.state, m.analysis, "mode " + std::to_string(i + 1));
    ++(m.analysis.stable ? stable : unstable);
  }
  EXPECT_GE(stable, 1);
  EXPECT_GE(unstable, 1);
}

// Home under (0, -f, 0): the straight strips, solved by Newton from the
// previous load's state (continuation), which stays on the straight branch.
// Inextensible (the paper's model), the axial forces are not determined at
// home (a self-stress, docs/model.md §14), and the margin depends on how the load
// is split between the strips. Newton's minimum-norm steps give a split
// within 0.2 % of f/3 per strip, which the sway load feels only to second
// order (the sum of the strips' sway stiffnesses is linear in the forces to
// first order). With axial compliance the split is determined.
struct Column {
  std::shared_ptr<const Manipulator> manipulator;
  Inputs home = make_inputs({-0.04, 0, 0, 0, 0.04, 0});
};
Column column(int segments, bool axial) {
  Model m = default_model();
  m.discretization = {segments, axial};
  return {make_manipulator(m)};
}

// Solves the straight branch at load f from *x, returns the analysis.
EquilibriumAnalysis straight_branch(const Column& c, double f, VectorXd* x) {
  ForwardEquilibrium p(c.manipulator, c.home, Wrench(0, -f, 0));
  const SolveReport rep = make_forward_backend("newton")->solve(p, x);
  EXPECT_TRUE(rep.converged()) << "f = " << f << ": " << rep.message;
  const ForwardLayout& L = p.layout();
  const bool axial = c.manipulator->model.discretization.axial_compliance;
  // Straight: every revolute joint at zero, to what |r|_inf <= 1e-10 leaves
  // along the sway, whose stiffness vanishes at the buckling load (measured
  // up to 3e-9 rad; a buckled branch would bend by 1e-2 rad or more).
  for (int j = 0; j < kNumLimbs; ++j)
    for (int i = 0; i < L.np; i += axial ? 2 : 1) EXPECT_NEAR((*x)(L.theta(j) + i), 0.0, 1e-6);
  for (int j = 0; j < kNumLimbs; ++j) EXPECT_NEAR((*x)(L.wrench(j) + 1), -f / 3, 0.01 * f / 3);  // the split
  return analyze_forward_state(p, *x);
}

VectorXd unloaded_straight(const Column& c) {
  const ForwardEquilibrium p(c.manipulator, c.home, Wrench::Zero());
  return p.straight_state(Pose(0, 0.25, 0));
}

const double kEI = StripProperties().bending_stiffness();  // 0.0214583 N m^2
const double kL = StripProperties().length;
const double kSwayLoad = 3 * M_PI * M_PI * kEI / (kL * kL);  // 10.166 N

TEST(Stability, AStraightColumnPastItsBucklingLoadIsUnstable) {
  // With axial compliance, n = 10: the tip wrenches are unique, and the
  // closure constraints independent (the chart needs rank 9).
  const Column c = column(10, true);
  VectorXd x = unloaded_straight(c);
  int unstable = 0;
  for (double f : {5.0, 15.0}) {  // below and past the sway load
    const EquilibriumAnalysis a = straight_branch(c, f, &x);
    const ForwardEquilibrium p(c.manipulator, c.home, Wrench(0, -f, 0));
    expect_agreement(p, x, a, "straight column at " + std::to_string(f) + " N");
    EXPECT_EQ(a.stable, f < kSwayLoad);
    unstable += !a.stable;
  }
  EXPECT_EQ(unstable, 1);
}

// The load where the straight branch's margin changes sign: continuation in
// 1 N steps up to the first negative margin, then bisection to 1e-7 N.
double sway_buckling_load(int segments, bool axial) {
  const Column c = column(segments, axial);
  VectorXd x = unloaded_straight(c);
  double below = 0, above = 0;
  VectorXd x_below = x;
  for (double f = 1; f <= 20; f += 1) {
    if (straight_branch(c, f, &x).stability_margin < 0) {
      above = f;
      break;
    }
    below = f;
    x_below = x;
  }
  EXPECT_GT(above, 0) << "no sign change up to 20 N";
  while (above - below > 1e-7) {
    const double mid = 0.5 * (below + above);
    VectorXd xm = x_below;
    if (straight_branch(c, mid, &xm).stability_margin > 0) {
      below = mid;
      x_below = xm;
    } else {
      above = mid;
    }
  }
  return 0.5 * (below + above);
}

TEST(Stability, HomeLosesStabilityAtTheSwayBucklingLoadOfThreeStrips) {
  // The n-R linkage converges to the elastica with error O(1/n^2) (docs/model.md
  // §3). Measured: -0.013 % at n = 80 (inextensible), so 1 % holds with a
  // margin of 80; the error quarters with each doubling of n, and the
  // Richardson limit is 3 pi^2 EI / L^2 itself.
  for (bool axial : {false, true}) {
    SCOPED_TRACE(axial ? "axial compliance" : "inextensible");
    const double f20 = sway_buckling_load(20, axial), f40 = sway_buckling_load(40, axial),
                 f80 = sway_buckling_load(80, axial);
    const double order_ratio = (f20 - f40) / (f40 - f80);  // 4 for an error c / n^2 (+ a constant)
    const double limit = f80 + (f80 - f40) / 3;
    std::cout << std::setprecision(10) << "[stability] sway buckling load, "
              << (axial ? "axial compliance" : "inextensible") << ": " << f20 << ", " << f40 << ", " << f80
              << " N at n = 20, 40, 80 against 3 pi^2 EI / L^2 = " << kSwayLoad << " N; at n = 80 "
              << f80 / kSwayLoad - 1 << " relative, error ratio " << order_ratio << ", extrapolated "
              << limit / kSwayLoad - 1 << "\n";
    EXPECT_LT(std::abs(f80 / kSwayLoad - 1), 0.01);
    EXPECT_NEAR(order_ratio, 4.0, 0.2);  // order 2 +- 0.07
    // Inextensible, the remainder O(1/n^4) ~ (1e-4)^2 (measured 4e-9).
    // With axial compliance the platform can turn a little in the sway (its
    // rotation is held by the strips' axial stiffness, not rigidly), which
    // lowers the limit itself (measured by 3.6e-5).
    EXPECT_NEAR(limit / kSwayLoad, 1.0, axial ? 1e-4 : 1e-6);
  }
}

}  // namespace
}  // namespace ppcm
