#include "ppcm/problems/wrench_chart.hpp"

#include <cmath>

#include <Eigen/LU>

#include "ppcm/core/small_angle.hpp"

#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"

namespace ppcm {

using se2::Vec2;

WrenchChart::WrenchChart(std::shared_ptr<const Manipulator> manipulator, const Pose& pose, const Wrench& load)
    : manipulator_(std::move(manipulator)), pose_(pose), load_(load) {
  const Model& m = manipulator_->model;
  spatial_load_ << load(0), load(1), pose(0) * load(1) - pose(1) * load(0) + load(2);
  for (int j = 0; j < kNumLimbs; ++j) clamps_[j] = clamp_frame(m, j, pose);
  const double EI = m.strips[0].bending_stiffness(), L = m.strips[0].length;
  wrench_scale_ << EI / (L * L), EI / (L * L), EI / L, EI / (L * L), EI / (L * L), EI / L;
}

ChartPoint WrenchChart::make_point() const {
  ChartPoint p;
  for (auto& limb : p.limbs) {
    limb.passive.resize(manipulator_->passive_joints_per_limb);
    limb.J_passive.setZero(manipulator_->passive_joints_per_limb, 6);
  }
  return p;
}

// From the clamp towards the base. beta is the tangent angle of the strip
// after the current joint; with spatial F = (f, m_O), a revolute joint at p
// carries the moment m_O - p x f, and an axial joint along e the force e.f.
void WrenchChart::shoot_limb(int j, const Eigen::Vector3d& F, bool with_jacobian, LimbShot* shot) const {
  const LimbChain& chain = manipulator_->chains[j];
  const Rail& rail = manipulator_->model.rails[j];
  const bool axial = manipulator_->model.discretization.axial_compliance;
  const int n = manipulator_->model.discretization.segments;
  const double l = chain.segment_length;
  const Vec2 f = F.head<2>();
  const double mO = F(2);

  // Forward-mode derivatives in 6 columns: the tip wrench F (3), then the
  // clamp's position and angle (3).
  using Row6 = Eigen::Matrix<double, 1, 6>;
  Vec2 p = clamps_[j].t;
  double beta = clamps_[j].angle;
  Eigen::Matrix<double, 2, 6> dp = Eigen::Matrix<double, 2, 6>::Zero();
  Row6 dbeta = Row6::Zero();
  if (with_jacobian) {
    dp(0, 3) = dp(1, 4) = 1.0;
    dbeta(5) = 1.0;
  }
  // e = (cos beta, sin beta) by one rotation product per joint, with the
  // joint's small angle through small_angle_sin_omc: libm's sincos per
  // joint was a third of a global search's time (perf).
  double cb = std::cos(beta), sb = std::sin(beta);
  for (int i = n - 1; i >= 0; --i) {
    const Vec2 e(cb, sb), e_perp = se2::perp(e);
    const int k = passive_revolute_index(manipulator_->model.discretization, i);
    double length = (i == n - 1) ? 0.5 * l : l;
    if (axial) {
      const double ka = chain.passive_stiffness(k + 1);
      const double delta = e.dot(f) / ka;
      shot->passive(k + 1) = delta;
      length += delta;
      if (with_jacobian) {
        Row6 ddelta = e_perp.dot(f) * dbeta;
        ddelta(0) += e.x();
        ddelta(1) += e.y();
        ddelta /= ka;
        shot->J_passive.row(k + 1) = ddelta;
        dp -= e * ddelta;
      }
    }
    if (with_jacobian) dp -= length * e_perp * dbeta;
    p -= length * e;
    const double inv_kb = 1.0 / chain.passive_stiffness(k);  // one division, not seven
    const double theta = (mO - se2::cross(p, f)) * inv_kb;
    shot->passive(k) = theta;
    if (i == n / 2) shot->middle = p;
    if (with_jacobian) {
      // d(m_O - p x f) = dm_O - (dp x f) - (p x df)
      Row6 dtheta = -f.y() * dp.row(0) + f.x() * dp.row(1);
      dtheta(0) += p.y();
      dtheta(1) -= p.x();
      dtheta(2) += 1.0;
      dtheta *= inv_kb;
      shot->J_passive.row(k) = dtheta;
      dbeta -= dtheta;
    }
    beta -= theta;
    double st, omc;
    small_angle_sin_omc(theta, &st, &omc);
    const double ct = 1.0 - omc, cn = cb * ct + sb * st;  // rotation by -theta
    sb = sb * ct - cb * st;
    cb = cn;
  }
  const Vec2 e(cb, sb);
  if (with_jacobian) dp -= 0.5 * l * se2::perp(e) * dbeta;
  p -= 0.5 * l * e;

  const Vec2 normal = se2::perp(rail.direction);
  shot->offset = (p - rail.origin).dot(normal);
  shot->along = (p - rail.origin).dot(rail.direction);
  // psi = (clamp angle - base tangent angle at psi = 0) - total turning,
  // the first term on its principal branch: no wrap of the turning, so a
  // strip coiled once more is not the same input (it leaves the limits).
  shot->psi = std::remainder(clamps_[j].angle - base_tangent_angle(rail, 0.0), 2.0 * M_PI) - (clamps_[j].angle - beta);
  if (with_jacobian) {
    shot->J_shot.row(0) = normal.transpose() * dp;
    shot->J_shot.row(1) = rail.direction.transpose() * dp;
    shot->J_shot.row(2) = dbeta;
  }
}

bool WrenchChart::shoot(const ChartWrenches& z, bool with_jacobian, ChartPoint* point) const {
  if (!z.allFinite()) return false;
  const Eigen::Vector3d F3 = spatial_load_ - z.head<3>() - z.tail<3>();
  for (int j = 0; j < kNumLimbs; ++j) {
    const Eigen::Vector3d F = j < 2 ? Eigen::Vector3d(z.segment<3>(3 * j)) : F3;
    LimbShot& s = point->limbs[j];
    shoot_limb(j, F, with_jacobian, &s);
    point->offsets(j) = s.offset;
    point->inputs(2 * j) = s.along;
    point->inputs(2 * j + 1) = s.psi;
    if (with_jacobian) {
      // limbs 1, 2 see their own block of z; limb 3 sees -(F_1 + F_2).
      Eigen::Matrix<double, 3, 6> J = Eigen::Matrix<double, 3, 6>::Zero();
      const Eigen::Matrix3d J_shot_F = s.J_shot.leftCols<3>();
      if (j < 2) {
        J.middleCols<3>(3 * j) = J_shot_F;
      } else {
        J.leftCols<3>() = -J_shot_F;
        J.rightCols<3>() = -J_shot_F;
      }
      point->J_offsets_z.row(j) = J.row(0);
      point->J_along_z.row(j) = J.row(1);
      point->J_psi_z.row(j) = J.row(2);
    }
  }
  return point->offsets.allFinite() && point->inputs.allFinite();
}

bool WrenchChart::compliance(const ChartPoint& point, Eigen::Matrix3d* C) const {
  // dF_e / d pose and dF_e / d load for F_e = (fx, fy, x fy - y fx + mz).
  Eigen::Matrix3d Fe_pose = Eigen::Matrix3d::Zero(), Fe_load = Eigen::Matrix3d::Identity();
  Fe_pose(2, 0) = load_(1);
  Fe_pose(2, 1) = -load_(0);
  Fe_load(2, 0) = -pose_(1);
  Fe_load(2, 1) = pose_(0);
  Eigen::Matrix<double, 9, 9> G = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 9, 3> rhs = Eigen::Matrix<double, 9, 3>::Zero();
  const double c = std::cos(pose_(2)), s = std::sin(pose_(2));
  for (int j = 0; j < kNumLimbs; ++j) {
    const Eigen::Matrix3d J_F = point.limbs[j].J_shot.leftCols<3>();
    const Eigen::Matrix3d J_clamp = point.limbs[j].J_shot.rightCols<3>();
    // The clamp (position, angle) against the pose: (x, y) + R(phi) a_j, phi + const.
    const Vec2& a = manipulator_->model.attachments[j];
    Eigen::Matrix3d clamp_pose = Eigen::Matrix3d::Identity();
    clamp_pose(0, 2) = -s * a.x() - c * a.y();
    clamp_pose(1, 2) = c * a.x() - s * a.y();
    G.block<3, 3>(3 * j, 6) = J_clamp * clamp_pose;
    if (j < 2) {
      G.block<3, 3>(3 * j, 3 * j) = J_F;
    } else {
      G.block<3, 3>(3 * j, 0) = -J_F;
      G.block<3, 3>(3 * j, 3) = -J_F;
      G.block<3, 3>(3 * j, 6) += J_F * Fe_pose;
      rhs.middleRows<3>(3 * j) = -J_F * Fe_load;
    }
  }
  Eigen::PartialPivLU<Eigen::Matrix<double, 9, 9>> lu(G);
  if (!(lu.rcond() > 1e-14)) return false;
  *C = lu.solve(rhs).bottomRows<3>();
  return C->allFinite();
}

Eigen::VectorXd WrenchChart::inverse_unknowns(const ChartWrenches& z, const ChartPoint& point) const {
  const InverseLayout L{manipulator_->passive_joints_per_limb};
  Eigen::VectorXd y(L.size());
  y.head<6>() = point.inputs;
  for (int j = 0; j < kNumLimbs; ++j) y.segment(L.theta(j), L.np) = point.limbs[j].passive;
  y.segment<6>(L.wrench(0)) = z;
  y.segment<3>(L.wrench(2)) = spatial_load_ - z.head<3>() - z.tail<3>();
  return y;
}

Eigen::MatrixXd WrenchChart::inverse_unknowns_jacobian(const ChartPoint& point) const {
  const InverseLayout L{manipulator_->passive_joints_per_limb};
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(L.size(), 6);
  for (int j = 0; j < kNumLimbs; ++j) {
    J.row(2 * j) = point.J_along_z.row(j);
    J.row(2 * j + 1) = point.J_psi_z.row(j);
    const auto J_theta_F = point.limbs[j].J_passive.leftCols<3>();
    if (j < 2) {
      J.block(L.theta(j), 3 * j, L.np, 3) = J_theta_F;
      J.block<3, 3>(L.wrench(j), 3 * j).setIdentity();
    } else {
      J.block(L.theta(j), 0, L.np, 3) = -J_theta_F;
      J.block(L.theta(j), 3, L.np, 3) = -J_theta_F;
      J.block<3, 3>(L.wrench(j), 0) = -Eigen::Matrix3d::Identity();
      J.block<3, 3>(L.wrench(j), 3) = -Eigen::Matrix3d::Identity();
    }
  }
  return J;
}

ChartWrenches WrenchChart::wrenches_of(const Eigen::VectorXd& y) const {
  const InverseLayout L{manipulator_->passive_joints_per_limb};
  return y.segment<6>(L.wrench(0));
}

}  // namespace ppcm
