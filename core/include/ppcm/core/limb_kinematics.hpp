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

// Higher derivatives of the tip point. With d_c = d p_tip / d theta_c and
// omega the joints' angular rates (1 revolute, 0 prismatic): for a set of
// joints with largest index c, each further derivative by a joint a applies
// omega_a perp to d_c (a joint before c turns the chain after c; one after
// c, or a second prismatic, leaves it). So
//   d^2 p_tip / (d theta_i d theta_k)              = omega_e perp(d_c),
//   d^3 p_tip / (d theta_i d theta_k d theta_l)    = -omega_a omega_b d_c,
// c the largest of the indices and {e} / {a, b} the others (one c removed).
se2::Vec2 limb_tip_point_third_derivative(const LimbKinematics& kin, int i, int k, int l);

// g(a) = d/d theta_a sum_{i,k} P(i, k) f . d^2 p_tip/(d theta_i d theta_k)
// with P (m x m) and f held: the joint gradient of <P, limb_tip_force_hessian>.
// O(m^2), without forming the third-derivative tensor. The solvers use the
// O(m) shells form below; this one is the tests' reference for it.
void limb_tip_force_hessian_gradient(const LimbKinematics& kin, const se2::Vec2& f,
                                     const Eigen::Ref<const Eigen::MatrixXd>& P, Eigen::Ref<Eigen::VectorXd> g);

// Both contractions with P need P only through its shells, grouped by the
// larger index c of each pair (i, k):
//   shells(c) = omega_c P(c, c) + sum_{i<c} omega_i (P(i, c) + P(c, i)).
// A P of low rank (U G U^T) has them in O(m) from prefix sums of omega_i u_i,
// so that the compliance gradient needs no m x m matrix (issue 11).
// The gradient above from the shells, O(m); g may be the shells' own vector.
void limb_tip_force_hessian_gradient_from_shells(const LimbKinematics& kin, const se2::Vec2& f,
                                                 const Eigen::Ref<const Eigen::VectorXd>& shells,
                                                 Eigen::Ref<Eigen::VectorXd> g);
// s with <P, limb_tip_force_hessian(f)> = f . s for every f:
//   s = sum_c shells(c) (perp(v_c) - omega_c p_tip). O(m).
se2::Vec2 limb_tip_force_hessian_contraction(const LimbKinematics& kin, const Eigen::Ref<const Eigen::VectorXd>& shells);

// g(a) = d/d theta_a sum_i Q.col(i) . d p_tip/d theta_i with Q (2 x m) held:
// the joint gradient of <Q, limb_tip_point_jacobian>. O(m).
void limb_tip_point_jacobian_gradient(const LimbKinematics& kin,
                                      const Eigen::Ref<const Eigen::Matrix<double, 2, Eigen::Dynamic>>& Q,
                                      Eigen::Ref<Eigen::VectorXd> g);

// The strip's shape: base point, the passive revolute joints' points, tip.
std::vector<se2::Vec2> strip_points(const LimbChain& chain, const LimbKinematics& kin);

}  // namespace ppcm
