// Eliminating one limb's passive joints from the linearised equilibrium.
// The joint block K_p - K_J of the Newton matrix is lower triangular (the
// axis of joint i moves only with the joints before it) and K_J is
// semi-separable, K_J(i,k) = omega_k a_i - omega_i a_k with a = f . perp(v),
// so a solve is one forward substitution with two running sums: O(n).
// Used by the structured forward Newton and by the inverse Gauss-Newton.
#pragma once

#include <Eigen/Core>

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/limb_kinematics.hpp"

namespace ppcm {

class LimbElimination {
 public:
  // At the limb's kinematics and its spatial tip wrench F.
  void prepare(const LimbChain& chain, const LimbKinematics& kin, const Eigen::Vector3d& F);
  // b <- (K_p - K_J)^-1 b over the passive joints.
  void solve(Eigen::Ref<Eigen::VectorXd> b) const;
  // K_J's block of passive rows and actuated columns (q, psi): how the joint
  // torques J_p^T F change with the inputs.
  Eigen::Matrix<double, Eigen::Dynamic, 2> input_coupling() const;

 private:
  const LimbChain* chain_ = nullptr;
  const LimbKinematics* kin_ = nullptr;
  Eigen::VectorXd a_;  // f . perp(v_i) for every joint of the chain
};

}  // namespace ppcm
