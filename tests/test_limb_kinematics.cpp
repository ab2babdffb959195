// Limb chains and their product-of-exponentials kinematics
// (core/include/ppcm/core/limb_chain.hpp, limb_kinematics.hpp): the reference
// configuration against docs/model.md §2 and §4, and every derivative against
// central differences at random joint values, on chains with and without
// the axial compliance and on tilted, offset rails.
//
// Tolerances. Central differences with step h = 1e-6 have truncation error
// h^2/6 |f'''| and round-off ~ eps |f| / h. Here f is a tip pose or point
// (|f| <= 0.5 m, derivatives of order L = 0.25 m and below) or a joint torque
// J^T F with |F| ~ 1 N, so truncation is ~1e-13 and round-off ~1e-10. The
// tolerance 1e-7 absolute + 1e-7 relative keeps a margin of ~1000 over both
// and still exposes any wrong entry larger than 1e-7 (the smallest
// non-zero entries here, e.g. K_J terms of a 1 N force times a 0.0125 m lever,
// are ~1e-2).
#include <algorithm>
#include <functional>
#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "finite_differences.hpp"

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/limb_kinematics.hpp"
#include "ppcm/core/model.hpp"
#include "ppcm/core/se2.hpp"
#include "ppcm/core/small_angle.hpp"

namespace {

namespace se2 = ppcm::se2;
using ppcm::JointType;
using ppcm::LimbChain;
using ppcm::LimbKinematics;
using ppcm::Model;
using se2::SE2;
using se2::Vec2;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using Matrix2X = Eigen::Matrix<double, 2, Eigen::Dynamic>;

constexpr double kStep = 1e-6;
constexpr double kFdTol = 1e-7;      // see the header comment
constexpr double kExactTol = 1e-12;  // closed-form geometry of O(1) values
constexpr int kRandomPoints = 5;

using ppcm::testing_support::matrices_near;

// The chains under test: the default model's limb, the same with the axial
// compliance, and a short chain on a tilted, offset rail with another strip.
struct ChainCase {
  std::string name;
  Model model;
  int limb;
};

std::vector<ChainCase> chain_cases() {
  std::vector<ChainCase> cases;
  cases.push_back({"default", ppcm::default_model(), 1});
  Model axial = ppcm::default_model();
  axial.discretization.axial_compliance = true;
  cases.push_back({"axial", axial, 0});
  Model tilted = ppcm::default_model();
  tilted.discretization.segments = 7;
  tilted.discretization.axial_compliance = true;
  tilted.rails[2].origin = Vec2(0.05, -0.02);
  tilted.rails[2].direction = se2::unit(0.4);
  tilted.strips[2].length = 0.2;
  tilted.strips[2].thickness = 0.0004;
  cases.push_back({"tilted rail", tilted, 2});
  return cases;
}

// q, psi within the default limits, passive revolutes ~0.1 rad (a visibly
// bent strip), axial joints ~1 mm (exaggerated; the kinematics is exact).
VectorXd random_joints(const LimbChain& chain, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  VectorXd x(chain.num_joints());
  x(0) = 0.2 * u(rng);
  x(1) = 2.0 * u(rng);
  for (int i = 2; i < chain.num_joints(); ++i)
    x(i) = chain.types[i] == JointType::kRevolute ? 0.1 * u(rng) : 1e-3 * u(rng);
  return x;
}

LimbKinematics kinematics(const LimbChain& chain, const VectorXd& joints) {
  LimbKinematics kin;
  kin.resize(chain.num_joints());
  ppcm::limb_forward_kinematics(chain, joints, &kin);
  return kin;
}

MatrixXd central_difference(const std::function<VectorXd(const VectorXd&)>& f, const VectorXd& x, double h = kStep) {
  return ppcm::testing_support::central_difference(f, x, h);
}

// --- the reference configuration (docs/model.md §2, §4) ---------------------------

TEST(LimbChain, StructureAndStiffness) {
  Model m = ppcm::default_model();
  const ppcm::StripProperties& s = m.strips[0];
  const double l = s.length / m.discretization.segments;
  for (bool axial : {false, true}) {
    SCOPED_TRACE(axial ? "axial" : "inextensible");
    m.discretization.axial_compliance = axial;
    const LimbChain c = ppcm::make_limb_chain(m, 0);
    const int n = m.discretization.segments;
    ASSERT_EQ(c.num_passive(), axial ? 2 * n : n);
    ASSERT_EQ(c.num_joints(), c.num_passive() + 2);
    EXPECT_EQ(c.types[0], JointType::kPrismatic);
    EXPECT_EQ(c.types[1], JointType::kRevolute);
    EXPECT_DOUBLE_EQ(c.segment_length, l);
    EXPECT_DOUBLE_EQ(c.strip_length, s.length);
    // EI = 206e9 * 0.01 * 0.0005^3 / 12 = 0.0214583 N m^2 (docs/model.md §12).
    EXPECT_NEAR(s.bending_stiffness(), 0.0214583, 1e-7);
    for (int seg = 0; seg < n; ++seg) {
      const int r = ppcm::passive_revolute_index(m.discretization, seg);
      EXPECT_EQ(c.types[2 + r], JointType::kRevolute);
      EXPECT_DOUBLE_EQ(c.passive_stiffness(r), s.bending_stiffness() / l);
      if (axial) {
        EXPECT_EQ(c.types[3 + r], JointType::kPrismatic);
        EXPECT_DOUBLE_EQ(c.passive_stiffness(r + 1), s.axial_stiffness() / l);
      }
    }
  }
}

TEST(LimbKinematics, ZeroJointsGiveAStraightStripAlongTheRailNormal) {
  for (const ChainCase& cc : chain_cases()) {
    SCOPED_TRACE(cc.name);
    const LimbChain c = ppcm::make_limb_chain(cc.model, cc.limb);
    const ppcm::Rail& rail = cc.model.rails[cc.limb];
    const double L = cc.model.strips[cc.limb].length;
    const double alpha0 = std::atan2(rail.direction.y(), rail.direction.x()) + M_PI / 2;
    const Vec2 e0 = se2::unit(alpha0);
    const LimbKinematics kin = kinematics(c, VectorXd::Zero(c.num_joints()));
    EXPECT_TRUE(matrices_near(kin.tip.t, rail.origin + L * e0, kExactTol));
    EXPECT_NEAR(kin.tip.angle, alpha0, kExactTol);
    // Base, then the joints at the segment midpoints, then the tip.
    const std::vector<Vec2> pts = ppcm::strip_points(c, kin);
    const int n = cc.model.discretization.segments;
    ASSERT_EQ(static_cast<int>(pts.size()), n + 2);
    EXPECT_TRUE(matrices_near(pts.front(), rail.origin, kExactTol));
    for (int i = 0; i < n; ++i)
      EXPECT_TRUE(matrices_near(pts[1 + i], rail.origin + (0.5 + i) * c.segment_length * e0, kExactTol));
  }
  // The default rail: the strip goes from (0, 0) straight up to (0, L).
  const LimbChain c = ppcm::make_limb_chain(ppcm::default_model(), 0);
  const LimbKinematics kin = kinematics(c, VectorXd::Zero(c.num_joints()));
  EXPECT_TRUE(matrices_near(kin.tip.t, Vec2(0.0, 0.25), kExactTol));
  EXPECT_NEAR(kin.tip.angle, M_PI / 2, kExactTol);
}

TEST(LimbKinematics, ActuatedJointsSlideAlongTheRailAndTilt) {
  for (const ChainCase& cc : chain_cases()) {
    SCOPED_TRACE(cc.name);
    const LimbChain c = ppcm::make_limb_chain(cc.model, cc.limb);
    const ppcm::Rail& rail = cc.model.rails[cc.limb];
    const double L = cc.model.strips[cc.limb].length;
    const double q = 0.07, psi = 0.3;
    VectorXd x = VectorXd::Zero(c.num_joints());
    x(0) = q;
    x(1) = psi;
    const LimbKinematics kin = kinematics(c, x);
    const double alpha = ppcm::base_tangent_angle(rail, psi);
    EXPECT_NEAR(alpha, std::atan2(rail.direction.y(), rail.direction.x()) + M_PI / 2 + psi, kExactTol);
    EXPECT_TRUE(matrices_near(kin.tip.t, rail.origin + q * rail.direction + L * se2::unit(alpha), kExactTol));
    EXPECT_NEAR(kin.tip.angle, alpha, kExactTol);
  }
  // psi > 0 tilts the default strip towards -x (docs/model.md §2).
  const LimbChain c = ppcm::make_limb_chain(ppcm::default_model(), 0);
  VectorXd x = VectorXd::Zero(c.num_joints());
  x(1) = 0.2;
  EXPECT_LT(kinematics(c, x).tip.t.x(), -0.04);  // -L sin(0.2) = -0.0497
  x(1) = -0.2;
  EXPECT_GT(kinematics(c, x).tip.t.x(), 0.04);
}

TEST(LimbKinematics, AxialJointsLengthenAStraightStrip) {
  Model m = ppcm::default_model();
  m.discretization.axial_compliance = true;
  const LimbChain c = ppcm::make_limb_chain(m, 0);
  const double stretch = 1e-4;  // per segment
  VectorXd x = VectorXd::Zero(c.num_joints());
  for (int i = 2; i < c.num_joints(); ++i)
    if (c.types[i] == JointType::kPrismatic) x(i) = stretch;
  const LimbKinematics kin = kinematics(c, x);
  EXPECT_TRUE(matrices_near(kin.tip.t, Vec2(0.0, 0.25 + 20 * stretch), kExactTol));
  EXPECT_NEAR(kin.tip.angle, M_PI / 2, kExactTol);
}

// --- derivatives against central differences --------------------------------

// Joint i moves the tip by exp(J_i d theta_i) g_tip. Only joint i changes, so
// g(theta + h e_i) g(theta - h e_i)^-1 = exp(2 h J_i) exactly: the difference
// below has no truncation error at all, only round-off.
TEST(LimbKinematics, SpatialJacobianMovesTheTipFrame) {
  std::mt19937 rng(101);
  for (const ChainCase& cc : chain_cases()) {
    SCOPED_TRACE(cc.name);
    const LimbChain c = ppcm::make_limb_chain(cc.model, cc.limb);
    for (int n = 0; n < kRandomPoints; ++n) {
      const VectorXd x = random_joints(c, rng);
      const LimbKinematics kin = kinematics(c, x);
      MatrixXd fd(3, c.num_joints());
      for (int i = 0; i < c.num_joints(); ++i) {
        VectorXd xp = x, xm = x;
        xp(i) += kStep;
        xm(i) -= kStep;
        fd.col(i) = se2::log(se2::compose(kinematics(c, xp).tip, se2::inverse(kinematics(c, xm).tip))) / (2 * kStep);
      }
      EXPECT_TRUE(matrices_near(kin.spatial_jacobian, fd, kFdTol, kFdTol));
      // The tip frame itself: its angle is the base tangent plus the revolutes.
      double angle = ppcm::base_tangent_angle(cc.model.rails[cc.limb], x(1));
      for (int i = 2; i < c.num_joints(); ++i)
        if (c.types[i] == JointType::kRevolute) angle += x(i);
      EXPECT_NEAR(kin.tip.angle, angle, kExactTol);
    }
  }
}

TEST(LimbKinematics, TipPointJacobian) {
  std::mt19937 rng(102);
  for (const ChainCase& cc : chain_cases()) {
    SCOPED_TRACE(cc.name);
    const LimbChain c = ppcm::make_limb_chain(cc.model, cc.limb);
    for (int n = 0; n < kRandomPoints; ++n) {
      const VectorXd x = random_joints(c, rng);
      Matrix2X Jp(2, c.num_joints());
      ppcm::limb_tip_point_jacobian(kinematics(c, x), Jp);
      const MatrixXd fd = central_difference([&](const VectorXd& y) { return VectorXd(kinematics(c, y).tip.t); }, x);
      EXPECT_TRUE(matrices_near(Jp, fd, kFdTol, kFdTol));
    }
  }
}

TEST(LimbKinematics, WrenchJacobianIsTheDerivativeOfJointTorques) {
  std::mt19937 rng(103);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const ChainCase& cc : chain_cases()) {
    SCOPED_TRACE(cc.name);
    const LimbChain c = ppcm::make_limb_chain(cc.model, cc.limb);
    const int m = c.num_joints();
    for (int n = 0; n < kRandomPoints; ++n) {
      const VectorXd x = random_joints(c, rng);
      const Eigen::Vector3d F(u(rng), u(rng), 0.3 * u(rng));  // ~1 N, moment about the origin
      MatrixXd K_J(m, m);
      ppcm::limb_wrench_jacobian(kinematics(c, x), F, K_J);
      const MatrixXd fd = central_difference(
          [&](const VectorXd& y) { return VectorXd(kinematics(c, y).spatial_jacobian.transpose() * F); }, x);
      EXPECT_TRUE(matrices_near(K_J, fd, kFdTol, kFdTol));
      // Strictly lower triangular: an axis moves only with the joints before it.
      EXPECT_EQ(MatrixXd(K_J.triangularView<Eigen::Upper>()).norm(), 0.0);
    }
  }
}

TEST(LimbKinematics, TipForceHessian) {
  std::mt19937 rng(104);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const ChainCase& cc : chain_cases()) {
    SCOPED_TRACE(cc.name);
    const LimbChain c = ppcm::make_limb_chain(cc.model, cc.limb);
    const int m = c.num_joints();
    for (int n = 0; n < kRandomPoints; ++n) {
      const VectorXd x = random_joints(c, rng);
      const Vec2 f(u(rng), u(rng));
      MatrixXd H(m, m);
      ppcm::limb_tip_force_hessian(kinematics(c, x), f, H);
      // The gradient of f . p_tip, differenced once more.
      const MatrixXd fd = central_difference(
          [&](const VectorXd& y) {
            Matrix2X Jp(2, m);
            ppcm::limb_tip_point_jacobian(kinematics(c, y), Jp);
            return VectorXd(Jp.transpose() * f);
          },
          x);
      EXPECT_TRUE(matrices_near(H, fd, kFdTol, kFdTol));
      EXPECT_TRUE(matrices_near(H, H.transpose(), 0.0));
      // Spot check against a second difference of f . p itself; its round-off
      // is eps |f.p| / h^2, so h = 1e-4 (truncation h^2 |f''''| ~ 1e-9).
      const double h2 = 1e-4;
      auto fp = [&](const VectorXd& y) { return f.dot(kinematics(c, y).tip.t); };
      for (int i : {2, m / 2, m - 1}) {
        for (int k : {0, 1, i}) {
          VectorXd pp = x, pm = x, mp = x, mm = x;
          pp(i) += h2, pp(k) += h2;
          pm(i) += h2, pm(k) -= h2;
          mp(i) -= h2, mp(k) += h2;
          mm(i) -= h2, mm(k) -= h2;
          const double second = (fp(pp) - fp(pm) - fp(mp) + fp(mm)) / (4 * h2 * h2);
          EXPECT_NEAR(H(i, k), second, 1e-6 * (1.0 + std::abs(second))) << "entry (" << i << ", " << k << ")";
        }
      }
    }
  }
}

// The kinematics' sin a and 1 - cos a against long double references
// (1 - cos a as 2 sin^2(a/2), free of cancellation) on the three branches:
// the short series (|a| <= 1/8), the long one (|a| <= 0.5) and libm
// beyond. Measured, in ulp (2^-52 relative): 1.5 on the series in
// Estrin's form (1.2 in Horner's), 2.0 on the libm branch (s^2 / (1 + c));
// 4 ulp is the bound. A wrong or missing coefficient shows as 1e-12
// relative (the a^15 term at 0.5; the a^9 term at 1/8 is 2e-13) or far
// more.
TEST(SmallAngle, SinAndOneMinusCosAreCorrectlyRoundedToAFewUlp) {
  double worst = 0;
  for (int i = -2000; i <= 2000; ++i) {
    const double a = 0.7 * i / 2000.0 + 1e-4 * std::sin(3.1 * i);  // covers 0, tiny, and both branches
    double s, omc;
    ppcm::small_angle_sin_omc(a, &s, &omc);
    const long double al = a, half = std::sin(al / 2);
    const long double s_ref = std::sin(al), omc_ref = 2 * half * half;
    if (a == 0.0) {
      EXPECT_EQ(s, 0.0);
      EXPECT_EQ(omc, 0.0);
      continue;
    }
    const double ulp = 2.220446049250313e-16;
    const double es = double(std::abs((s - s_ref) / s_ref)) / ulp;
    const double ec = double(std::abs((omc - omc_ref) / omc_ref)) / ulp;
    EXPECT_LE(es, 4.0) << "sin at a = " << a;
    EXPECT_LE(ec, 4.0) << "1 - cos at a = " << a;
    worst = std::max({worst, es, ec});
  }
  RecordProperty("worst_ulp", std::to_string(worst));
}

}  // namespace
