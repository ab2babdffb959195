// The derivatives that the backends are given by problems/: the dense
// residual Jacobian of ForwardEquilibrium (the paper's eq. 8, with its K_J
// block, which is what makes Newton converge quadratically) and the
// constraint Jacobian, energy gradient and Lagrangian Hessian of
// EnergyEquilibrium, all against central differences at random bent,
// unbalanced states (the equations need not hold for a derivative test).
//
// Tolerances. A central difference with step h = 1e-6 has truncation error
// h^2/6 |r'''| and round-off ~ eps |r| / h. The residuals here are O(1)
// (closure of a 0.25 m strip, ~1 N wrenches, joint torques ~0.3 N m), and
// the axial joints' K theta (stiffness EA/l = 8e7 N/m times ~1e-7 m, ten
// times a realistic axial strain) is ~10 N, so round-off is <= ~2e-9 and
// truncation ~1e-13. The comparison allows 1e-7 absolute plus 1e-7 relative
// per entry: a margin of ~50 over the largest expected error, while the
// smallest entries that matter (K_J terms ~1 N x 0.0125 m) are 1e5 times
// larger than the tolerance.
#include <functional>
#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "finite_differences.hpp"

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/model.hpp"
#include "ppcm/core/se2.hpp"
#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/problems/limb_elimination.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using ppcm::EnergyEquilibrium;
using ppcm::ForwardEquilibrium;
using ppcm::Inputs;
using ppcm::JointType;
using ppcm::Model;
using ppcm::Wrench;
using Multipliers = Eigen::Matrix<double, 9, 1>;

constexpr double kStep = 1e-6;
constexpr double kFdTol = 1e-7;  // see the header comment
constexpr int kRandomPoints = 4;

using ppcm::testing_support::matrices_near;

MatrixXd central_difference(const std::function<VectorXd(const VectorXd&)>& f, const VectorXd& x, double h = kStep) {
  return ppcm::testing_support::central_difference(f, x, h);
}

struct ModelCase {
  std::string name;
  Model model;
};

// The default model, with and without the axial compliance, and a
// non-default geometry (tilted, offset rails, clamp angles, shifted
// attachments, fewer segments) where sign errors cannot hide behind zeros.
std::vector<ModelCase> model_cases() {
  std::vector<ModelCase> cases;
  cases.push_back({"default", ppcm::default_model()});
  Model axial = ppcm::default_model();
  axial.discretization.axial_compliance = true;
  cases.push_back({"axial", axial});
  Model odd = ppcm::default_model();
  odd.discretization.segments = 8;
  odd.discretization.axial_compliance = true;
  odd.rails[0] = {Eigen::Vector2d(-0.02, 0.01), ppcm::se2::unit(0.15)};
  odd.rails[2] = {Eigen::Vector2d(0.03, -0.01), ppcm::se2::unit(-0.1)};
  odd.attachments = {Eigen::Vector2d(-0.05, 0.01), Eigen::Vector2d(0.01, -0.02), Eigen::Vector2d(0.035, 0.015)};
  odd.clamp_angles = {0.1, -0.15, 0.05};
  odd.strips[1].length = 0.22;
  cases.push_back({"non-default geometry", odd});
  return cases;
}

class Sampler {
 public:
  explicit Sampler(unsigned seed) : rng_(seed) {}
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  double symmetric(double a) { return uniform(-a, a); }

  Inputs inputs(const Model& m) {
    Inputs u;
    for (int j = 0; j < ppcm::kNumLimbs; ++j) {
      u(2 * j) = uniform(m.prismatic_limits.min, m.prismatic_limits.max);
      u(2 * j + 1) = uniform(m.revolute_limits.min, m.revolute_limits.max);
    }
    return u;
  }
  Wrench load() { return {symmetric(1.0), symmetric(1.0), symmetric(0.05)}; }
  // Revolute joints ~0.05 rad; axial joints ~1e-7 m (ten times the strain
  // of a 1 N axial force, so that K theta stays O(10) N).
  void joints(const ppcm::LimbChain& c, Eigen::Ref<VectorXd> theta) {
    for (int i = 0; i < c.num_passive(); ++i)
      theta(i) = c.types[2 + i] == JointType::kRevolute ? symmetric(0.05) : symmetric(1e-7);
  }
  Eigen::Vector3d pose() { return {symmetric(0.01), 0.24 + symmetric(0.01), 0.05 + symmetric(0.05)}; }

 private:
  std::mt19937 rng_;
};

// A random forward state: bent strips, ~1 N spatial wrenches (moment about
// the origin ~0.3 N m), pose near (0, 0.24, 0.05).
VectorXd random_forward_state(const ForwardEquilibrium& p, Sampler& s) {
  const ppcm::ForwardLayout& L = p.layout();
  VectorXd x(L.size());
  for (int j = 0; j < ppcm::kNumLimbs; ++j) {
    s.joints(p.chain(j), x.segment(L.theta(j), L.np));
    x.segment<3>(L.wrench(j)) << s.symmetric(1.0), s.symmetric(1.0), s.symmetric(0.3);
  }
  x.segment<3>(L.pose()) = s.pose();
  return x;
}

VectorXd random_energy_variables(const EnergyEquilibrium& p, Sampler& s) {
  const ppcm::EnergyLayout& L = p.layout();
  VectorXd x(L.size());
  for (int j = 0; j < ppcm::kNumLimbs; ++j) s.joints(p.chain(j), x.segment(L.theta(j), L.np));
  x.segment<3>(L.pose()) = s.pose();
  return x;
}

Multipliers random_multipliers(Sampler& s) {
  Multipliers lambda;
  for (int j = 0; j < ppcm::kNumLimbs; ++j) lambda.segment<3>(3 * j) << s.symmetric(1.0), s.symmetric(1.0), s.symmetric(0.05);
  return lambda;
}

// --- ForwardEquilibrium ------------------------------------------------------

TEST(ForwardEquilibriumJacobian, MatchesCentralDifferencesOfTheResidual) {
  Sampler s(201);
  for (const ModelCase& mc : model_cases()) {
    for (int n = 0; n < kRandomPoints; ++n) {
      SCOPED_TRACE(mc.name + ", point " + std::to_string(n));
      const ForwardEquilibrium p(mc.model, s.inputs(mc.model), s.load());
      ppcm::ForwardData data = p.make_data();
      const VectorXd x = random_forward_state(p, s);
      VectorXd r;
      MatrixXd J;
      ASSERT_TRUE(p.evaluate(x, &r, &J, data));
      ppcm::ForwardData fd_data = p.make_data();
      const MatrixXd fd = central_difference(
          [&](const VectorXd& y) {
            VectorXd ry;
            EXPECT_TRUE(p.evaluate(y, &ry, nullptr, fd_data));
            return ry;
          },
          x);
      EXPECT_TRUE(matrices_near(J, fd, kFdTol, kFdTol));
      // The joint blocks alone, so that a K_J error is named as such.
      const ppcm::ForwardLayout& L = p.layout();
      for (int j = 0; j < ppcm::kNumLimbs; ++j) {
        SCOPED_TRACE("joint block of limb " + std::to_string(j + 1));
        EXPECT_TRUE(matrices_near(J.block(L.joint_row(j), L.theta(j), L.np, L.np),
                                  fd.block(L.joint_row(j), L.theta(j), L.np, L.np), kFdTol, kFdTol));
      }
      // The residual without the Jacobian is the same residual.
      VectorXd r_only;
      ASSERT_TRUE(p.evaluate(x, &r_only, nullptr, data));
      EXPECT_TRUE(matrices_near(r_only, r, 0.0));
    }
  }
}

// At zero wrenches K_J vanishes, so the joint block is K_p exactly: the
// difference test above is what checks K_J; this pins the stiffness part.
TEST(ForwardEquilibriumJacobian, JointBlockIsTheStiffnessWithoutWrenches) {
  Sampler s(202);
  for (const ModelCase& mc : model_cases()) {
    SCOPED_TRACE(mc.name);
    const ForwardEquilibrium p(mc.model, s.inputs(mc.model), s.load());
    ppcm::ForwardData data = p.make_data();
    VectorXd x = random_forward_state(p, s);
    const ppcm::ForwardLayout& L = p.layout();
    x.segment(L.wrench(0), 9).setZero();
    VectorXd r;
    MatrixXd J;
    ASSERT_TRUE(p.evaluate(x, &r, &J, data));
    for (int j = 0; j < ppcm::kNumLimbs; ++j)
      EXPECT_TRUE(matrices_near(J.block(L.joint_row(j), L.theta(j), L.np, L.np),
                                MatrixXd(p.chain(j).passive_stiffness.asDiagonal()), 0.0));
  }
}

// The structured Newton's limb elimination against the dense joint block
// (K_p - K_J, the Jacobian's passive rows and columns): Y = block^-1 B by
// its substitution, and J_p Y summed on the way. The substitution is a
// triangular solve, backward stable: the componentwise backward error of
// Y is a small multiple of eps (bound 1e-13, against 2e-16; an error in
// a running sum shows as O(1)). J_p Y is the same products in another
// order: within 1e-13 of |J_p| |Y|.
TEST(LimbElimination, SolvesTheJointBlockAndProjectsOnTheTipJacobian) {
  Sampler s(203);
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (const ModelCase& mc : model_cases()) {
    SCOPED_TRACE(mc.name);
    const ForwardEquilibrium p(mc.model, s.inputs(mc.model), s.load());
    ppcm::ForwardData data = p.make_data();
    const VectorXd x = random_forward_state(p, s);
    VectorXd r;
    MatrixXd J;
    ASSERT_TRUE(p.evaluate(x, &r, &J, data));
    const ppcm::ForwardLayout& L = p.layout();
    for (int j = 0; j < ppcm::kNumLimbs; ++j) {
      SCOPED_TRACE("limb " + std::to_string(j + 1));
      const MatrixXd block = J.block(L.joint_row(j), L.theta(j), L.np, L.np);
      Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> B(L.np, 4);
      for (int i = 0; i < B.size(); ++i) B.data()[i] = unit(gen);
      auto Y = B;
      Eigen::Matrix<double, 3, 4> P;
      ppcm::LimbElimination e;
      e.prepare(p.chain(j), data.kin[j], x.segment<3>(L.wrench(j)));
      e.solve_and_project(Y, P);
      const MatrixXd Yd = Y;
      const MatrixXd residual = (block * Yd - MatrixXd(B)).cwiseAbs();
      const MatrixXd scale = block.cwiseAbs() * Yd.cwiseAbs() + MatrixXd(B).cwiseAbs();
      EXPECT_LT((residual.array() / scale.array()).maxCoeff(), 1e-13);
      const MatrixXd Jp = data.kin[j].spatial_jacobian.rightCols(L.np);
      const MatrixXd P_scale = Jp.cwiseAbs() * Yd.cwiseAbs();
      EXPECT_LT(((MatrixXd(P) - Jp * Yd).cwiseAbs().array() / P_scale.array()).maxCoeff(), 1e-13);
      // And plain solve gives the same Y (the same operations in the same
      // order: equal up to the compiler's contraction, if any).
      auto Z = B;
      e.solve(Z);
      EXPECT_TRUE(matrices_near(MatrixXd(Z), Yd, 0.0, 1e-14));
    }
  }
}

// --- EnergyEquilibrium -------------------------------------------------------

TEST(EnergyEquilibriumDerivatives, ConstraintJacobian) {
  Sampler s(211);
  for (const ModelCase& mc : model_cases()) {
    for (int n = 0; n < kRandomPoints; ++n) {
      SCOPED_TRACE(mc.name + ", point " + std::to_string(n));
      const EnergyEquilibrium p(mc.model, s.inputs(mc.model), s.load());
      ppcm::EnergyData data = p.make_data();
      const VectorXd x = random_energy_variables(p, s);
      VectorXd c;
      ASSERT_TRUE(p.evaluate_constraints(x, &c, data));
      MatrixXd A;
      p.constraint_jacobian(data, &A);
      ppcm::EnergyData fd_data = p.make_data();
      const MatrixXd fd = central_difference(
          [&](const VectorXd& y) {
            VectorXd cy;
            EXPECT_TRUE(p.evaluate_constraints(y, &cy, fd_data));
            return cy;
          },
          x);
      EXPECT_TRUE(matrices_near(A, fd, kFdTol, kFdTol));
    }
  }
}

TEST(EnergyEquilibriumDerivatives, EnergyGradient) {
  Sampler s(212);
  for (const ModelCase& mc : model_cases()) {
    for (int n = 0; n < kRandomPoints; ++n) {
      SCOPED_TRACE(mc.name + ", point " + std::to_string(n));
      const EnergyEquilibrium p(mc.model, s.inputs(mc.model), s.load());
      const VectorXd x = random_energy_variables(p, s);
      VectorXd g;
      p.energy_gradient(x, &g);
      const MatrixXd fd = central_difference([&](const VectorXd& y) { return VectorXd::Constant(1, p.energy(y)); }, x);
      EXPECT_TRUE(matrices_near(g, fd.transpose(), kFdTol, kFdTol));
    }
  }
}

// Hessian of sigma V - lambda . c against differences of its gradient
// sigma grad V - A^T lambda; sigma = 1 (the analysis) and 0.5 (an
// optimiser's objective factor).
TEST(EnergyEquilibriumDerivatives, LagrangianHessian) {
  Sampler s(213);
  for (const ModelCase& mc : model_cases()) {
    for (double sigma : {1.0, 0.5}) {
      for (int n = 0; n < kRandomPoints; ++n) {
        SCOPED_TRACE(mc.name + ", sigma " + std::to_string(sigma) + ", point " + std::to_string(n));
        const EnergyEquilibrium p(mc.model, s.inputs(mc.model), s.load());
        ppcm::EnergyData data = p.make_data();
        const VectorXd x = random_energy_variables(p, s);
        const Multipliers lambda = random_multipliers(s);
        ASSERT_TRUE(p.evaluate_constraints(x, nullptr, data));
        MatrixXd H;
        p.lagrangian_hessian(x, lambda, sigma, data, &H);
        ppcm::EnergyData fd_data = p.make_data();
        const MatrixXd fd = central_difference(
            [&](const VectorXd& y) {
              EXPECT_TRUE(p.evaluate_constraints(y, nullptr, fd_data));
              MatrixXd A;
              p.constraint_jacobian(fd_data, &A);
              VectorXd g;
              p.energy_gradient(y, &g);
              return VectorXd(sigma * g - A.transpose() * lambda);
            },
            x);
        EXPECT_TRUE(matrices_near(H, fd, kFdTol, kFdTol));
        EXPECT_TRUE(matrices_near(H, H.transpose(), 0.0));
      }
    }
  }
}

// The multipliers are the forward form's tip wrenches with the moment taken
// about the tip: with lambda_j = (f_j, m_O,j - p_tip,j x f_j), the joint
// part of grad V - A^T lambda is the forward residual's joint rows
// K_p theta_j - J_p^T F_j at any state, balanced or not.
TEST(EnergyEquilibriumDerivatives, MultipliersAreTheForwardTipWrenches) {
  Sampler s(214);
  for (const ModelCase& mc : model_cases()) {
    SCOPED_TRACE(mc.name);
    const Inputs u = s.inputs(mc.model);
    const Wrench load = s.load();
    const ForwardEquilibrium fwd(mc.model, u, load);
    const EnergyEquilibrium en(mc.model, u, load);
    const ppcm::ForwardLayout& FL = fwd.layout();
    const ppcm::EnergyLayout& EL = en.layout();
    const VectorXd x = random_forward_state(fwd, s);
    ppcm::ForwardData fdata = fwd.make_data();
    VectorXd r;
    ASSERT_TRUE(fwd.evaluate(x, &r, nullptr, fdata));

    VectorXd v(EL.size());
    Multipliers lambda;
    for (int j = 0; j < ppcm::kNumLimbs; ++j) {
      v.segment(EL.theta(j), EL.np) = x.segment(FL.theta(j), FL.np);
      lambda.segment<3>(3 * j) = fwd.tip_wrench_about_tip(x, j, fdata);
    }
    v.segment<3>(EL.pose()) = x.segment<3>(FL.pose());
    ppcm::EnergyData edata = en.make_data();
    ASSERT_TRUE(en.evaluate_constraints(v, nullptr, edata));
    MatrixXd A;
    en.constraint_jacobian(edata, &A);
    VectorXd g;
    en.energy_gradient(v, &g);
    const VectorXd grad_L = g - A.transpose() * lambda;
    for (int j = 0; j < ppcm::kNumLimbs; ++j)
      EXPECT_TRUE(matrices_near(grad_L.segment(EL.theta(j), EL.np), r.segment(FL.joint_row(j), FL.np), 1e-10, 1e-10));
  }
}

}  // namespace
