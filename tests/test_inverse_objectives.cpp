// The inverse problem's objectives and the compliance sensitivity under them:
// the tip point's third derivatives against finite differences of its
// second ones, C(y) against the equilibrium analysis, d<G, C>/dy and every
// objective's gradient against central differences, and the singular
// straight configuration reported as such.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/LU>

#include "ppcm/core/configuration.hpp"
#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/limb_kinematics.hpp"
#include "ppcm/problems/compliance_sensitivity.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/equilibrium_analysis.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"
#include "ppcm/problems/inverse_objectives.hpp"
#include "ppcm/solvers/forward_solve.hpp"

namespace ppcm {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

std::string sci(double v) {
  std::ostringstream s;
  s.precision(3);
  s << std::scientific << v;
  return s.str();
}

Model model_with(int segments, bool axial) {
  Model m = default_model();
  m.discretization.segments = segments;
  m.discretization.axial_compliance = axial;
  return m;
}

// --- tip point third derivatives ---------------------------------------------

// d^2 p_tip/(d theta_i d theta_k) from the existing tip-force Hessian.
std::array<MatrixXd, 2> tip_second_derivatives(const LimbChain& chain, const VectorXd& joints) {
  LimbKinematics kin;
  kin.resize(chain.num_joints());
  limb_forward_kinematics(chain, joints, &kin);
  std::array<MatrixXd, 2> D;
  for (int c = 0; c < 2; ++c) {
    D[c].resize(chain.num_joints(), chain.num_joints());
    limb_tip_force_hessian(kin, se2::Vec2::Unit(c), D[c]);
  }
  return D;
}

// Joints of a bent chain: revolute ~0.1 rad, axial ~1e-3 m (large, so that
// their terms are visible at all).
VectorXd bent_joints(const LimbChain& chain, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  VectorXd q(chain.num_joints());
  for (int i = 0; i < chain.num_joints(); ++i)
    q(i) = chain.types[i] == JointType::kRevolute ? 0.1 * u(rng) : 1e-3 * u(rng);
  return q;
}

// Central differences of the second derivatives, step 1e-6: truncation
// ~h^2 |p''''| ~ 1e-12 m, round-off ~eps 0.25 m / h ~ 3e-11 m; the third
// derivatives are ~0.1 m (lever arms). Tolerance 1e-8 m.
TEST(TipPointDerivatives, ThirdDerivativeMatchesDifferencesOfTheSecond) {
  std::mt19937 rng(11);
  for (bool axial : {false, true}) {
    SCOPED_TRACE(axial ? "axial joints" : "revolute joints only");
    const Model m = model_with(4, axial);
    const LimbChain chain = make_limb_chain(m, 1);
    const int n = chain.num_joints();
    const VectorXd q = bent_joints(chain, rng);
    LimbKinematics kin;
    kin.resize(n);
    limb_forward_kinematics(chain, q, &kin);
    const double h = 1e-6;
    double worst = 0;
    for (int l = 0; l < n; ++l) {
      VectorXd qp = q, qm = q;
      qp(l) += h;
      qm(l) -= h;
      const auto Dp = tip_second_derivatives(chain, qp), Dm = tip_second_derivatives(chain, qm);
      for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) {
          const se2::Vec2 fd((Dp[0](i, k) - Dm[0](i, k)) / (2 * h), (Dp[1](i, k) - Dm[1](i, k)) / (2 * h));
          const se2::Vec2 exact = limb_tip_point_third_derivative(kin, i, k, l);
          worst = std::max(worst, (exact - fd).lpNorm<Eigen::Infinity>());
          ASSERT_NEAR(exact(0), fd(0), 1e-8) << i << " " << k << " " << l;
          ASSERT_NEAR(exact(1), fd(1), 1e-8) << i << " " << k << " " << l;
        }
    }
    RecordProperty(axial ? "third_derivative_fd_error_axial" : "third_derivative_fd_error", sci(worst));
  }
}

// The O(m^2) contractions against the plain sums over the third-derivative
// tensor: the same numbers up to round-off of sums of ~m^3 terms ~0.1.
TEST(TipPointDerivatives, ContractionsEqualTheTensorSums) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1, 1);
  for (bool axial : {false, true}) {
    SCOPED_TRACE(axial ? "axial joints" : "revolute joints only");
    const LimbChain chain = make_limb_chain(model_with(5, axial), 2);
    const int n = chain.num_joints();
    LimbKinematics kin;
    kin.resize(n);
    limb_forward_kinematics(chain, bent_joints(chain, rng), &kin);
    const MatrixXd P = MatrixXd::NullaryExpr(n, n, [&] { return u(rng); });  // not symmetric
    const Eigen::Matrix<double, 2, Eigen::Dynamic> Q = Eigen::Matrix<double, 2, Eigen::Dynamic>::NullaryExpr(
        2, n, [&] { return u(rng); });
    const se2::Vec2 f(u(rng), u(rng));
    VectorXd g_h(n), g_a(n);
    limb_tip_force_hessian_gradient(kin, f, P, g_h);
    limb_tip_point_jacobian_gradient(kin, Q, g_a);
    MatrixXd D2x(n, n), D2y(n, n);
    limb_tip_force_hessian(kin, se2::Vec2::UnitX(), D2x);
    limb_tip_force_hessian(kin, se2::Vec2::UnitY(), D2y);
    for (int a = 0; a < n; ++a) {
      double sum_h = 0, sum_a = 0;
      for (int i = 0; i < n; ++i) {
        sum_a += Q(0, i) * D2x(i, a) + Q(1, i) * D2y(i, a);
        for (int k = 0; k < n; ++k) sum_h += P(i, k) * f.dot(limb_tip_point_third_derivative(kin, i, k, a));
      }
      EXPECT_NEAR(g_h(a), sum_h, 1e-13) << "joint " << a;
      EXPECT_NEAR(g_a(a), sum_a, 1e-13) << "joint " << a;
    }
    // The shells of P: the contraction with the tip-force Hessian is f . s.
    VectorXd shells(n);
    for (int c = 0; c < n; ++c) {
      shells(c) = kin.spatial_jacobian(2, c) * P(c, c);
      for (int i = 0; i < c; ++i) shells(c) += kin.spatial_jacobian(2, i) * (P(i, c) + P(c, i));
    }
    const se2::Vec2 s = limb_tip_force_hessian_contraction(kin, shells);
    EXPECT_NEAR(s.x(), P.cwiseProduct(D2x).sum(), 1e-13);
    EXPECT_NEAR(s.y(), P.cwiseProduct(D2y).sum(), 1e-13);
  }
}

// --- equilibria ---------------------------------------------------------------

struct EquilibriumCase {
  std::string name;
  Model model;
  Inputs inputs;
  Wrench load;
};

// Bent, loaded equilibria: the tool's example (limb order changed, a
// moment), a second one with the tilts reversed and another load, and the
// example with the axial compliance on.
std::vector<EquilibriumCase> equilibrium_cases(int segments = 20) {
  const Inputs example = (Inputs() << -0.06, 0.3, 0.0, 0.1, 0.05, -0.2).finished();
  const Inputs other = (Inputs() << -0.08, -0.25, 0.01, -0.15, 0.07, 0.2).finished();
  return {{"example", model_with(segments, false), example, Wrench(1.0, -2.0, 0.05)},
          {"other", model_with(segments, false), other, Wrench(-0.5, -1.0, -0.02)},
          {"example, axial", model_with(segments, true), example, Wrench(1.0, -2.0, 0.05)}};
}

struct Equilibrium {
  ForwardEquilibrium forward;
  Eigen::VectorXd state;  // forward layout
  EquilibriumAnalysis analysis;
  Pose pose() const { return state.segment<3>(forward.layout().pose()); }
};

Equilibrium solve(const EquilibriumCase& c) {
  ForwardSolveOptions opt;
  opt.solver = "newton";
  const ForwardResult r = solve_forward(c.model, c.inputs, c.load, opt);
  EXPECT_TRUE(r.report.converged()) << r.report.message;
  ForwardEquilibrium forward(c.model, c.inputs, c.load);
  return {forward, r.state, analyze_forward_state(forward, r.state)};
}

const std::vector<Equilibrium>& equilibria() {
  static const std::vector<Equilibrium> all = [] {
    std::vector<Equilibrium> v;
    for (const EquilibriumCase& c : equilibrium_cases()) v.push_back(solve(c));
    return v;
  }();
  return all;
}

InverseEquilibrium inverse_at(const Equilibrium& e) {
  return InverseEquilibrium(e.forward.model(), e.pose(), e.forward.load());
}

TEST(ComplianceSensitivity, EqualsTheEquilibriumAnalysis) {
  for (size_t i = 0; i < equilibria().size(); ++i) {
    const Equilibrium& e = equilibria()[i];
    SCOPED_TRACE(equilibrium_cases()[i].name);
    ASSERT_TRUE(e.analysis.stable);
    ASSERT_TRUE(e.analysis.stiffness.has_value());
    const InverseEquilibrium inv = inverse_at(e);
    const VectorXd y = inv.pack(e.forward.inputs(), e.state);
    Eigen::Matrix3d C;
    ASSERT_TRUE(compliance_sensitivity(inv, y, &C, nullptr, nullptr));
    const double rel = (C - e.analysis.compliance).norm() / e.analysis.compliance.norm();
    EXPECT_LT(rel, 1e-8) << "C =\n" << C << "\nanalysis =\n" << e.analysis.compliance;
    RecordProperty("relative_difference_" + std::to_string(i), sci(rel));
  }
}

// Fourth-order central differences of a scalar function over every
// component of y. The fourth order is needed: the stiffness objectives go
// through K = C^-1 with C's eigenvalues 4000 apart (the strips are nearly
// inextensible), and a second-order difference at h = 1e-5 is off by 4e-4 of
// |g| (measured), at 1e-7 by 5e-8 but then round-off dominates. Steps: 1e-5
// for inputs and joints (rad, m; values 0.01..1), 1e-3 for the wrenches (N,
// values ~1, on which C depends only through H, linearly before inversion):
// the small wrench components of the gradient would otherwise drown in the
// round-off eps |f| / h.
VectorXd central_gradient(const std::function<double(const VectorXd&)>& f, const InverseLayout& L, const VectorXd& y) {
  VectorXd g(y.size());
  auto at = [&](int k, double step) {
    VectorXd z = y;
    z(k) += step;
    return f(z);
  };
  for (int k = 0; k < y.size(); ++k) {
    const double h = k >= L.wrench(0) ? 1e-3 : 1e-5;
    g(k) = (8 * (at(k, h) - at(k, -h)) - (at(k, 2 * h) - at(k, -2 * h))) / (12 * h);
  }
  return g;
}

// Each block of y (inputs, joints, wrenches: different units) compared
// relative to its own |fd|_inf, so that the small wrench components are
// judged on their own scale, with a floor of 1e-8 |fd|_inf of all y: the
// round-off of the differences themselves (measured up to 5e-10 of it, e.g.
// 1e-11 on a prismatic input whose exact derivative is 0).
::testing::AssertionResult gradients_near(const InverseLayout& L, const VectorXd& analytic, const VectorXd& fd,
                                          double tol, double* error = nullptr) {
  if (analytic.size() != fd.size()) return ::testing::AssertionFailure() << "size " << analytic.size();
  struct Block {
    const char* name;
    int start, size;
  };
  const double floor = 1e-8 / tol * fd.lpNorm<Eigen::Infinity>();
  std::ostringstream fail;
  for (const Block& b : {Block{"inputs", 0, 6}, Block{"joints", L.theta(0), 3 * L.np}, Block{"wrenches", L.wrench(0), 9}}) {
    const double scale = fd.segment(b.start, b.size).lpNorm<Eigen::Infinity>() + floor;
    Eigen::Index k;
    const double worst = (analytic - fd).segment(b.start, b.size).cwiseAbs().maxCoeff(&k) / scale;
    if (error) *error = std::max(*error, worst);
    if (worst > tol)
      fail << b.name << " component " << b.start + k << ": analytic " << analytic(b.start + k) << ", difference "
           << fd(b.start + k) << " (relative to the block's |g|_inf = " << scale << ": " << worst << "); ";
  }
  if (fail.str().empty()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << fail.str();
}

// G = S^-1 R S^-1 for a random R, S = diag(1, 1, 1/l): <G, C> = <R, C~>
// with the scaled compliance of inverse_objectives.hpp, in which every entry
// is in m/N and counts alike.
Eigen::Matrix3d random_weight(std::mt19937& rng, double length) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Matrix3d G;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) G(i, k) = u(rng) * (i == 2 ? length : 1.0) * (k == 2 ? length : 1.0);
  return G;
}

// An off-equilibrium y near e: inputs, joints and wrenches moved randomly
// (the compliance is defined there too, M is regular nearby).
VectorXd perturbed(const InverseEquilibrium& inv, const VectorXd& y, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  const InverseLayout& L = inv.layout();
  VectorXd z = y;
  for (int i = 0; i < 6; ++i) z(i) += 0.01 * u(rng);
  for (int j = 0; j < kNumLimbs; ++j)
    for (int i = 0; i < L.np; ++i)  // revolute 0.01 rad, axial 1e-8 m (their values are ~1e-8 m)
      z(L.theta(j) + i) += (inv.forward().chain(j).types[2 + i] == JointType::kRevolute ? 0.01 : 1e-8) * u(rng);
  for (int i = 0; i < 9; ++i) z(L.wrench(0) + i) += 0.2 * u(rng);
  return z;
}

// Tolerance of the gradient checks, relative per block. The difference's
// truncation (h^4 |f^(5)|) and round-off (eps |f| / h, amplified by the
// conditioning of M) measure at most 2e-8 here (the worst of each test is
// recorded as a property); 1e-7 leaves a margin of 5, while a
// missing term (the pose corner's f-dependence, psi's share of dA) shows
// as 3e-2 to 1.
constexpr double kGradientTol = 1e-7;

// d<G, C>/dy from compliance_sensitivity against central differences of
// <G, C(y)>; the analytic gradient comes back in *g.
void expect_compliance_gradient(const InverseEquilibrium& inv, const VectorXd& y, const Eigen::Matrix3d& G,
                                VectorXd* g, double* worst) {
  Eigen::Matrix3d C;
  ASSERT_TRUE(compliance_sensitivity(inv, y, &C, &G, g));
  ASSERT_EQ(g->size(), inv.layout().size());
  const VectorXd fd = central_gradient(
      [&](const VectorXd& z) {
        Eigen::Matrix3d Cz;
        EXPECT_TRUE(compliance_sensitivity(inv, z, &Cz, nullptr, nullptr));
        return (G.array() * Cz.array()).sum();
      },
      inv.layout(), y);
  EXPECT_TRUE(gradients_near(inv.layout(), *g, fd, kGradientTol, worst));
}

// The equilibrium analysis (tip-held limb blocks, Schur complement on the
// admissible platform directions) and M^-1 are two factorisations of the
// same linear algebra. Measured: 2e-13 and 8e-15 relative without axial
// joints, 3e-9 with them (C itself agrees with an extended-precision LU of M
// to 3e-15 in all three; the analysis's error is likely its unscaled
// eigen-decomposition of the tip-held limb Hessian, whose absolute error
// eps EA/l falls on bending eigenvalues ~EI/l, 5e7 times smaller).
// 1e-8 is the bound asked of the two.
TEST(ComplianceSensitivity, GradientMatchesCentralDifferences) {
  std::mt19937 rng(5);
  double worst = 0;
  for (size_t i = 0; i < equilibria().size(); ++i) {
    const Equilibrium& e = equilibria()[i];
    const InverseEquilibrium inv = inverse_at(e);
    const VectorXd y_eq = inv.pack(e.forward.inputs(), e.state);
    const double l = characteristic_length(inv.model());
    for (int point = 0; point < 3; ++point) {
      SCOPED_TRACE(equilibrium_cases()[i].name + (point == 0 ? ", at the equilibrium" : ", off it"));
      const VectorXd y = point == 0 ? y_eq : perturbed(inv, y_eq, rng);
      const Eigen::Matrix3d G = random_weight(rng, l);
      VectorXd g;
      expect_compliance_gradient(inv, y, G, &g, &worst);
      // The prismatic inputs translate the chains and leave C unchanged.
      for (int j = 0; j < kNumLimbs; ++j) EXPECT_EQ(g(2 * j), 0.0);
    }
  }
  RecordProperty("worst_relative_error", sci(worst));
}

// The same away from any equilibrium, on a geometry where sign errors
// cannot hide behind zeros: tilted, offset rails, clamp angles, shifted
// attachments, strips of unequal length, axial joints. y: beam-theory strip
// shapes for a rotated pose, random wrenches.
TEST(ComplianceSensitivity, GradientMatchesCentralDifferencesOnAnOddGeometry) {
  Model odd = model_with(8, true);
  odd.rails[0] = {Eigen::Vector2d(-0.02, 0.01), se2::unit(0.15)};
  odd.rails[2] = {Eigen::Vector2d(0.03, -0.01), se2::unit(-0.1)};
  odd.attachments = {Eigen::Vector2d(-0.05, 0.01), Eigen::Vector2d(0.01, -0.02), Eigen::Vector2d(0.035, 0.015)};
  odd.clamp_angles = {0.1, -0.15, 0.05};
  odd.strips[1].length = 0.22;
  const Inputs u = (Inputs() << -0.05, 0.2, 0.01, -0.1, 0.06, 0.15).finished();
  const Pose pose(0.01, 0.2, 0.12);
  const Wrench load(0.3, -1.0, 0.02);
  const InverseEquilibrium inv(odd, pose, load);
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> w(-1, 1);
  VectorXd x = guess_state(inv.forward_at(u), pose);
  for (int j = 0; j < kNumLimbs; ++j)
    x.segment<3>(inv.forward().layout().wrench(j)) << w(rng), w(rng) - 1.0, 0.3 * w(rng);
  const VectorXd y = inv.pack(u, x);
  double worst = 0;
  for (int trial = 0; trial < 2; ++trial) {
    const Eigen::Matrix3d G = random_weight(rng, characteristic_length(odd));
    VectorXd g;
    expect_compliance_gradient(inv, y, G, &g, &worst);
  }
  RecordProperty("worst_relative_error", sci(worst));
}

// --- objectives ----------------------------------------------------------------

void expect_objective_gradient(const InverseObjective& obj, const InverseEquilibrium& inv, const VectorXd& y,
                               double* worst) {
  SCOPED_TRACE(obj.name());
  double v;
  VectorXd g;
  ASSERT_TRUE(obj.evaluate(inv, y, &v, &g));
  double v_only;
  ASSERT_TRUE(obj.evaluate(inv, y, &v_only, nullptr));
  EXPECT_EQ(v, v_only);
  const VectorXd fd = central_gradient(
      [&](const VectorXd& z) {
        double vz;
        EXPECT_TRUE(obj.evaluate(inv, z, &vz, nullptr));
        return vz;
      },
      inv.layout(), y);
  EXPECT_TRUE(gradients_near(inv.layout(), g, fd, kGradientTol, worst));
}

TEST(InverseObjectives, ValuesAndGradients) {
  std::mt19937 rng(8);
  double worst = 0;
  for (size_t i = 0; i < equilibria().size(); ++i) {
    const Equilibrium& e = equilibria()[i];
    SCOPED_TRACE(equilibrium_cases()[i].name);
    const InverseEquilibrium inv = inverse_at(e);
    const InverseLayout& L = inv.layout();
    const double l = characteristic_length(inv.model());
    const VectorXd y = perturbed(inv, inv.pack(e.forward.inputs(), e.state), rng);
    const Inputs ref = (Inputs() << 0.01, 0.2, -0.03, -0.1, 0.02, 0.05).finished();

    // Values by hand.
    const auto nearest = make_nearest_objective(ref, l);
    double v;
    ASSERT_TRUE(nearest->evaluate(inv, y, &v, nullptr));
    double expected = 0;
    for (int j = 0; j < kNumLimbs; ++j)
      expected += 0.5 * (std::pow((y(2 * j) - ref(2 * j)) / l, 2) + std::pow(y(2 * j + 1) - ref(2 * j + 1), 2));
    EXPECT_NEAR(v, expected, 1e-14 * expected);

    const auto energy = make_min_energy_objective();
    ASSERT_TRUE(energy->evaluate(inv, y, &v, nullptr));
    expected = 0;
    for (int j = 0; j < kNumLimbs; ++j)
      for (int k = 0; k < L.np; ++k)
        expected += 0.5 * inv.forward().chain(j).passive_stiffness(k) * std::pow(y(L.theta(j) + k), 2);
    EXPECT_NEAR(v, expected, 1e-14 * expected);

    Eigen::Matrix3d C;
    ASSERT_TRUE(compliance_sensitivity(inv, y, &C, nullptr, nullptr));
    const Eigen::Matrix3d K = C.inverse();
    const Eigen::Vector3d direction(1.0, 0.5, 2.0);
    const auto stiff = make_max_stiffness_objective(direction, l);
    ASSERT_TRUE(stiff->evaluate(inv, y, &v, nullptr));
    const Eigen::Vector3d e_scaled = Eigen::Vector3d(1.0, 0.5, 2.0 * l).normalized();  // (dx, dy, l dphi)
    const Eigen::Vector3d e_phys(e_scaled(0), e_scaled(1), l * e_scaled(2));           // S^-1 d~
    EXPECT_NEAR(v, e_phys.dot(C * e_phys), 1e-12 * v);

    // A target 30% stiffer in x, sheared: neither met nor far.
    Eigen::Matrix3d target = K;
    target(0, 0) *= 1.3;
    target(0, 2) += 0.1 * K(0, 2);
    target(2, 0) = target(0, 2);
    const auto shape = make_target_stiffness_objective(target);
    ASSERT_TRUE(shape->evaluate(inv, y, &v, nullptr));
    // |K_t^-1/2 (K - K_t) K_t^-1/2|_F^2 = tr((K_t^-1 K - I)^2), written without the root.
    const Eigen::Matrix3d D = target.inverse() * K - Eigen::Matrix3d::Identity();
    EXPECT_NEAR(v, (D * D).trace(), 1e-9 * v);

    for (const InverseObjective* obj : {nearest.get(), energy.get(), stiff.get(), shape.get()})
      expect_objective_gradient(*obj, inv, y, &worst);
    EXPECT_FALSE(nearest->uses_stiffness());
    EXPECT_FALSE(energy->uses_stiffness());
    EXPECT_TRUE(stiff->uses_stiffness());
    EXPECT_TRUE(shape->uses_stiffness());
  }
  RecordProperty("worst_relative_error", sci(worst));
}

// At an equilibrium whose own stiffness is the target, the objective is 0
// and stationary: |g| ~ |E| is round-off of K (~1e-10 relative).
TEST(InverseObjectives, TargetStiffnessIsZeroAndStationaryWhereMet) {
  const Equilibrium& e = equilibria()[0];
  const InverseEquilibrium inv = inverse_at(e);
  const VectorXd y = inv.pack(e.forward.inputs(), e.state);
  const auto shape = make_target_stiffness_objective(*e.analysis.stiffness);
  double v;
  VectorXd g;
  ASSERT_TRUE(shape->evaluate(inv, y, &v, &g));
  EXPECT_LT(v, 1e-18);
  // For scale: the gradient of the objective 30% off target.
  const auto off = make_target_stiffness_objective(1.3 * *e.analysis.stiffness);
  double v_off;
  VectorXd g_off;
  ASSERT_TRUE(off->evaluate(inv, y, &v_off, &g_off));
  EXPECT_LT(g.lpNorm<Eigen::Infinity>(), 1e-8 * g_off.lpNorm<Eigen::Infinity>());
}

// --- least-squares forms ---------------------------------------------------------

// Every objective with a least-squares form, at the perturbed points of
// ValuesAndGradients: 1/2 |r|^2 is evaluate()'s value and J^T r its
// gradient, and J is the central difference of r, row by row.
//
// Value: the same sums in another order (|E|_F^2 against 1/2 |sqrt(2) E|^2,
// e^T C e against |L^T e|^2): a few eps relative, asked to 1e-13.
// Gradient: two routes through the same factorised M (evaluate: one weight
// G; J^T r: the six unit weights, then combined), which differ by round-off
// only: measured 3e-15 relative per block (recorded as a property); asked
// 1e-12, far below the 3e-2..1 a wrong term shows.
// J: kGradientTol per row and block, for the reasons given there (measured
// 4e-9).
constexpr double kLeastSquaresGradientTol = 1e-12;

TEST(InverseObjectives, LeastSquaresFormsReproduceTheObjectives) {
  std::mt19937 rng(8);
  double worst_gradient = 0, worst_jacobian = 0;
  for (size_t i = 0; i < equilibria().size(); ++i) {
    const Equilibrium& e = equilibria()[i];
    SCOPED_TRACE(equilibrium_cases()[i].name);
    const InverseEquilibrium inv = inverse_at(e);
    const InverseLayout& L = inv.layout();
    const double l = characteristic_length(inv.model());
    const VectorXd y = perturbed(inv, inv.pack(e.forward.inputs(), e.state), rng);
    Eigen::Matrix3d C;
    ASSERT_TRUE(compliance_sensitivity(inv, y, &C, nullptr, nullptr));
    Eigen::Matrix3d target = C.inverse();
    target(0, 0) *= 1.3;
    target(1, 2) += 0.1 * target(1, 2);
    target(2, 1) = target(1, 2);
    const Inputs ref = (Inputs() << 0.01, 0.2, -0.03, -0.1, 0.02, 0.05).finished();
    const std::unique_ptr<InverseObjective> objectives[] = {
        make_nearest_objective(ref, l), make_min_energy_objective(), make_target_stiffness_objective(target),
        make_max_stiffness_objective(Eigen::Vector3d(1.0, 0.5, 2.0), l),
        make_max_stiffness_objective(Eigen::Vector3d::UnitX(), l)};
    int with_form = 0;
    for (const auto& obj : objectives) {
      if (!(obj->forms() & kLeastSquares)) continue;
      ++with_form;
      SCOPED_TRACE(obj->name());
      double v;
      VectorXd g, r, r_only;
      MatrixXd J;
      ASSERT_TRUE(obj->evaluate(inv, y, &v, &g));
      ASSERT_TRUE(obj->residuals(inv, y, &r, &J));
      ASSERT_TRUE(obj->residuals(inv, y, &r_only, nullptr));
      EXPECT_EQ(r, r_only);
      ASSERT_EQ(r.size(), obj->num_residuals(L));
      ASSERT_EQ(J.rows(), r.size());
      ASSERT_EQ(J.cols(), L.size());
      EXPECT_NEAR(0.5 * r.squaredNorm(), v, 1e-13 * v);
      EXPECT_TRUE(gradients_near(L, J.transpose() * r, g, kLeastSquaresGradientTol, &worst_gradient));
      for (int row = 0; row < r.size(); ++row) {
        const VectorXd fd = central_gradient(
            [&](const VectorXd& z) {
              VectorXd rz;
              EXPECT_TRUE(obj->residuals(inv, z, &rz, nullptr));
              return rz(row);
            },
            L, y);
        EXPECT_TRUE(gradients_near(L, J.row(row).transpose(), fd, kGradientTol, &worst_jacobian)) << "row " << row;
      }
    }
    EXPECT_EQ(with_form, 5);  // every objective has one
  }
  RecordProperty("worst_gradient_relative_error", sci(worst_gradient));
  RecordProperty("worst_jacobian_relative_error", sci(worst_jacobian));
}

// The O(n) block elimination against the dense LU of M, both through the
// one contraction: C and all of dC/dy, at each equilibrium and off it, with
// and without axial joints, at n = 20 and 80. Both solve the same regular
// system; their difference is the round-off of the two factorisations
// amplified by M's conditioning (measured: 2e-12 relative at worst, with
// axial joints, whose springs are 1e7 times the bending ones); 1e-7 leaves
// room for other models' conditioning, while a wrong block (a missing pose
// term, a limb's sign) shows as 1e-2 or more.
// structured must say the O(n) path answered: otherwise the comparison
// would be the dense path with itself.
TEST(ComplianceSensitivity, StructuredEqualsDense) {
  std::mt19937 rng(11);
  double worst = 0;
  for (int segments : {20, 80}) {
    const std::vector<EquilibriumCase> cases = equilibrium_cases(segments);
    for (const EquilibriumCase& c : cases) {
      const Equilibrium e = solve(c);
      const InverseEquilibrium inv = inverse_at(e);
      const VectorXd y_eq = inv.pack(e.forward.inputs(), e.state);
      for (int point = 0; point < 2; ++point) {
        SCOPED_TRACE(c.name + ", n = " + std::to_string(segments) + (point == 0 ? ", at the equilibrium" : ", off it"));
        const VectorXd y = point == 0 ? y_eq : perturbed(inv, y_eq, rng);
        Eigen::Matrix3d C_fast, C_dense;
        MatrixXd D_fast, D_dense;
        bool structured = false, dense_structured = true;
        ASSERT_TRUE(compliance_jacobian(inv, y, &C_fast, &D_fast, AnalysisMethod::kAutomatic, &structured));
        ASSERT_TRUE(compliance_jacobian(inv, y, &C_dense, &D_dense, AnalysisMethod::kDense, &dense_structured));
        EXPECT_TRUE(structured);
        EXPECT_FALSE(dense_structured);
        const double rc = (C_fast - C_dense).norm() / C_dense.norm();
        EXPECT_LT(rc, 1e-7) << "C =\n" << C_fast << "\ndense =\n" << C_dense;
        worst = std::max(worst, rc);
        for (int row = 0; row < 9; ++row)
          EXPECT_TRUE(gradients_near(inv.layout(), D_fast.row(row).transpose(), D_dense.row(row).transpose(), 1e-7,
                                     &worst))
              << "row " << row;
        // compliance_sensitivity with a weight is vec(G)^T D.
        const Eigen::Matrix3d G = random_weight(rng, characteristic_length(inv.model()));
        VectorXd g;
        Eigen::Matrix3d C;
        ASSERT_TRUE(compliance_sensitivity(inv, y, &C, &G, &g));
        const VectorXd from_D = D_dense.transpose() * Eigen::Map<const VectorXd>(G.data(), 9);
        EXPECT_TRUE(gradients_near(inv.layout(), g, from_D, 1e-7, &worst));
      }
    }
  }
  RecordProperty("worst_relative_difference", sci(worst));
}

// C from a long-double LU (full pivoting) of the whole KKT matrix: the
// reference near singular points, where both double paths lose digits.
Eigen::Matrix3d long_double_compliance(const InverseEquilibrium& inv, const VectorXd& y) {
  const InverseLayout& L = inv.layout();
  const int np = L.np;
  const EnergyEquilibrium energy(inv.manipulator(), inv.inputs_of(y), inv.load());
  const EnergyLayout& E = energy.layout();
  VectorXd x(E.size());
  x.head(3 * np) = y.segment(L.theta(0), 3 * np);
  x.tail<3>() = inv.pose();
  EnergyData d = energy.make_data();
  energy.evaluate_constraints(x, nullptr, d);
  Eigen::Matrix<double, 9, 1> lambda;
  for (int j = 0; j < kNumLimbs; ++j) {
    const Eigen::Vector3d F = y.segment<3>(L.wrench(j));
    lambda.segment<3>(3 * j) << F(0), F(1), F(2) - se2::cross(d.kin[j].tip.t, F.head<2>());
  }
  MatrixXd H, A;
  energy.lagrangian_hessian(x, lambda, 1.0, d, &H);
  energy.constraint_jacobian(d, &A);
  const int nx = E.size(), N = nx + 9;
  using LongMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  LongMatrix M = LongMatrix::Zero(N, N);
  M.topLeftCorner(nx, nx) = H.cast<long double>();
  M.bottomLeftCorner(9, nx) = A.cast<long double>();
  M.topRightCorner(nx, 9) = A.transpose().cast<long double>();
  LongMatrix rhs = LongMatrix::Zero(N, 3);
  rhs.block(E.pose(), 0, 3, 3).setIdentity();
  // No rank threshold: near a singular point the default one (eps N) would
  // call M singular and return another, smooth solution; a plain inverse
  // keeps the pole of C that the double paths see.
  Eigen::FullPivLU<LongMatrix> lu(M);
  lu.setThreshold(0.0L);
  const LongMatrix W = lu.solve(rhs);
  const Eigen::Matrix3d C = W.block(E.pose(), 0, 3, 3).cast<double>();
  return 0.5 * (C + C.transpose());
}

// Near a fold of the platform (the tip wrenches of an axial-joint
// equilibrium scaled by s: S, and with it M, is singular near s = 24.8119
// and 29.8480, where C has a pole, |C| from 0.08 up to 1e4), an answer must
// still be C: where either path says true, C is within 1e-4 of the
// long-double reference (the bound both claim: about 4 correct digits).
// Measured: 3e-8 at worst for the O(n) path and 4e-9 for the dense LU,
// both answering all the way into the poles. (The reference needs its
// rank threshold off: with the default one the long-double LU called M
// singular there and returned a smooth C, which made both paths look wrong
// by orders of magnitude.)
TEST(ComplianceSensitivity, AnswersNearAFoldAreAccurate) {
  const std::vector<EquilibriumCase> cases = equilibrium_cases(20);
  const auto it = std::find_if(cases.begin(), cases.end(), [](const EquilibriumCase& c) { return c.name == "example, axial"; });
  ASSERT_NE(it, cases.end());
  const Equilibrium e = solve(*it);
  const InverseEquilibrium inv = inverse_at(e);
  const VectorXd y_eq = inv.pack(e.forward.inputs(), e.state);
  const InverseLayout& L = inv.layout();
  int by_structured = 0, dense_answers = 0, dense_refusals = 0;
  double worst = 0, worst_dense = 0, largest = 0;
  for (double centre : {24.8119, 29.8480}) {
    for (int k = -40; k <= 40; ++k) {
      const double s = centre * (1 + 1e-6 * k * std::abs(k));  // dense near the centre, out to 1.6e-3
      VectorXd y = y_eq;
      y.segment(L.wrench(0), 9) *= s;
      const Eigen::Matrix3d C_ref = long_double_compliance(inv, y);
      largest = std::max(largest, C_ref.norm());
      Eigen::Matrix3d C;
      bool structured = false;
      if (compliance_jacobian(inv, y, &C, nullptr, AnalysisMethod::kAutomatic, &structured)) {
        by_structured += structured;
        const double error = (C - C_ref).norm() / C_ref.norm();
        worst = std::max(worst, error);
        EXPECT_LT(error, 1e-4) << "s = " << s << (structured ? " (O(n) path)" : " (dense path)") << ": C =\n" << C
                               << "\nreference =\n" << C_ref;
      }
      if (compliance_jacobian(inv, y, &C, nullptr, AnalysisMethod::kDense)) {
        ++dense_answers;
        const double error = (C - C_ref).norm() / C_ref.norm();
        worst_dense = std::max(worst_dense, error);
        EXPECT_LT(error, 1e-4) << "s = " << s << " (dense path): C =\n" << C << "\nreference =\n" << C_ref;
      } else {
        ++dense_refusals;
      }
    }
  }
  EXPECT_GT(by_structured, 0);
  EXPECT_GT(dense_answers, 0);
  EXPECT_GT(largest, 100.0);  // the scan reaches into the poles
  RecordProperty("by_structured", by_structured);
  RecordProperty("dense_answers", dense_answers);
  RecordProperty("dense_refusals", dense_refusals);
  RecordProperty("worst_relative_error", sci(worst));
  RecordProperty("worst_relative_error_dense", sci(worst_dense));
}

// --- the singular straight configuration ------------------------------------------

TEST(ComplianceSensitivity, FalseAtTheStraightHomeConfiguration) {
  const Model m = default_model();
  const StraightConfiguration home = straight_configuration(m);
  const InverseEquilibrium inv(m, home.pose, Wrench::Zero());
  const VectorXd y = inv.pack(home.inputs, inv.forward().straight_state(home.pose));
  Eigen::Matrix3d C;
  const Eigen::Matrix3d G = Eigen::Matrix3d::Identity();
  VectorXd g;
  EXPECT_FALSE(compliance_sensitivity(inv, y, &C, nullptr, nullptr));
  EXPECT_FALSE(compliance_sensitivity(inv, y, &C, &G, &g));
  EXPECT_FALSE(compliance_sensitivity(inv, y, &C, &G, &g, AnalysisMethod::kDense));
  double v;
  EXPECT_FALSE(make_max_stiffness_objective(Eigen::Vector3d::UnitX(), 0.25)->evaluate(inv, y, &v, nullptr));
  EXPECT_FALSE(make_target_stiffness_objective(Eigen::Matrix3d::Identity())->evaluate(inv, y, &v, &g));
  // Their least-squares forms refuse there too, with or without J.
  {
    VectorXd r;
    MatrixXd J;
    const std::unique_ptr<InverseObjective> stiffness[] = {
        make_max_stiffness_objective(Eigen::Vector3d::UnitX(), 0.25),
        make_target_stiffness_objective(Eigen::Matrix3d::Identity())};
    for (const auto& obj : stiffness) {
      EXPECT_FALSE(obj->residuals(inv, y, &r, nullptr)) << obj->name();
      EXPECT_FALSE(obj->residuals(inv, y, &r, &J)) << obj->name();
    }
  }
  // With axial joints the straight strips can stretch: A keeps its rank, M
  // is regular (rcond ~1e-8 after equilibration) and C is the analysis's
  // (tolerance as in EqualsTheEquilibriumAnalysis, for the same reason).
  {
    Model ma = m;
    ma.discretization.axial_compliance = true;
    const InverseEquilibrium inv_a(ma, home.pose, Wrench::Zero());
    const ForwardEquilibrium fwd_a(ma, home.inputs, Wrench::Zero());
    const VectorXd x_a = fwd_a.straight_state(home.pose);
    ASSERT_TRUE(compliance_sensitivity(inv_a, inv_a.pack(home.inputs, x_a), &C, nullptr, nullptr));
    const Eigen::Matrix3d Ca = analyze_forward_state(fwd_a, x_a).compliance;
    EXPECT_LT((C - Ca).norm() / Ca.norm(), 1e-8) << "C =\n" << C << "\nanalysis =\n" << Ca;
  }
  // The other objectives do not need a regular configuration.
  EXPECT_TRUE(make_min_energy_objective()->evaluate(inv, y, &v, &g));
  // Not finite, wrong size: false too.
  VectorXd bad = y;
  bad(7) = NAN;
  EXPECT_FALSE(compliance_sensitivity(inv, bad, &C, nullptr, nullptr));
  EXPECT_FALSE(compliance_sensitivity(inv, y.head(10), &C, nullptr, nullptr));
}

}  // namespace
}  // namespace ppcm
