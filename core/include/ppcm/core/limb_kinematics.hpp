// Product-of-exponentials kinematics of one limb chain:
//   g_tip(theta) = exp(zeta_1 theta_1) ... exp(zeta_m theta_m) g_tip,0,
// its spatial Jacobian J = [J_1 ... J_m] (J_i = Ad(exp(zeta_1 theta_1) ...
// exp(zeta_{i-1} theta_{i-1})) zeta_i), and the derivatives of J^T F.
//
// A spatial twist is (v, omega): v is the velocity of the body point at the
// world origin. A spatial wrench is (f, m_O): m_O is the moment about the
// world origin, so that joint torques are tau = J^T F.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/se2.hpp"

namespace ppcm {

// Workspace of one limb: sized once by resize(), reused without allocation.
struct LimbKinematics {
  se2::SE2 tip;
  Eigen::Matrix<double, 3, Eigen::Dynamic> spatial_jacobian;  // 3 x m

  void resize(int num_joints) { spatial_jacobian.resize(3, num_joints); }
  // Where the axis of revolute joint i currently is (undefined for prismatic).
  se2::Vec2 revolute_point(int i) const {
    return {-spatial_jacobian(1, i), spatial_jacobian(0, i)};
  }
};

// joints: all m joint values (q, psi, passive...). Fills tip and Jacobian.
void limb_forward_kinematics(const LimbChain& chain, const Eigen::Ref<const Eigen::VectorXd>& joints,
                             LimbKinematics* out);

// K_J = d(J^T F)/d theta with F a spatial wrench held fixed (m x m, strictly
// lower triangular: joint i's axis moves only with the joints before it).
// Entry (i, k), k < i: F^T ad(J_k) J_i.
void limb_wrench_jacobian(const LimbKinematics& kin, const Eigen::Vector3d& F,
                          Eigen::Ref<Eigen::MatrixXd> K_J);

// H(i, k) = f . d^2 p_tip / (d theta_i d theta_k) for a force f at the tip
// point (symmetric m x m). It is the geometric stiffness of a tip force.
void limb_tip_force_hessian(const LimbKinematics& kin, const se2::Vec2& f,
                            Eigen::Ref<Eigen::MatrixXd> H);

// d p_tip / d theta_i = v_i + omega_i perp(p_tip) (2 x m).
void limb_tip_point_jacobian(const LimbKinematics& kin, Eigen::Ref<Eigen::Matrix<double, 2, Eigen::Dynamic>> J);

// The strip's shape: base point, the passive revolute joints' points, tip.
std::vector<se2::Vec2> strip_points(const LimbChain& chain, const LimbKinematics& kin);

}  // namespace ppcm
