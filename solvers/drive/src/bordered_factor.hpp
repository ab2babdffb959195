// The bordered Jacobian of the continuation (path.cpp),
//   M = [J_x  g_t]   J_x = d residual / d x,  g_t = d residual / d t,
//       [  c^T   ]   c the border row (N + 1 entries),
// factored in O(n) without forming it. In the forward layout the joint rows
// against the joint columns are block-diagonal, each block K_p - K_J lower
// triangular with the positive diagonal K_p, and each limb's joint rows see
// only its own tip wrench (-J_p^T) and t. Eliminating the joints limb by
// limb (LimbElimination: one O(n) substitution per right-hand side) leaves
// a 13 x 13 Schur complement
//   S = M_RZ - M_RT T^-1 M_JZ
// on the wrenches, pose and t (rows: closure, platform, border), and
// det M = prod K_p * det S, so M and S have one determinant sign. Where S
// is singular (a singular M: a branch point, parallel straight strips) the
// solutions are minimum-norm in S's unknowns.
#pragma once

#include <array>
#include <memory>

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/QR>

#include "ppcm/core/limb_kinematics.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/problems/limb_elimination.hpp"
#include "ppcm/solvers/equilibrated_solve.hpp"

namespace ppcm {

// Equilibrated LU of a small square matrix, factored once and solved many
// times, with the sign of its determinant; minimum-norm least squares where
// its reciprocal condition is below singular_rcond.
class SignedFactor {
 public:
  void compute(const Eigen::MatrixXd& A, double singular_rcond);
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const;
  int det_sign() const { return det_sign_; }  // 0 where singular
  bool minimum_norm() const { return minimum_norm_; }

 private:
  Equilibration<Eigen::MatrixXd> eq_;
  Eigen::MatrixXd scaled_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod_;
  bool minimum_norm_ = false;
  int det_sign_ = 0;
};

class BorderedFactor {
 public:
  BorderedFactor() = default;
  // The eliminations point into this object's kinematics: no copies.
  BorderedFactor(const BorderedFactor&) = delete;
  BorderedFactor& operator=(const BorderedFactor&) = delete;

  // At x, with data evaluated there (problem.evaluate_at), g_t = dG/dt (N)
  // and the border row c (N + 1). A held pose makes the platform rows
  // pose - held. False where the structure does not hold (a passive
  // stiffness not positive) or S is not finite: then nothing is factored.
  bool compute(const ForwardEquilibrium& problem, const ForwardData& data, const Eigen::VectorXd& x,
               const Eigen::VectorXd& g_t, const Eigen::VectorXd& row, double singular_rcond);
  // M^-1 b (N + 1).
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const;
  int det_sign() const { return schur_.det_sign(); }
  // M is singular: the tangent is not unique and det_sign() is 0.
  bool singular() const { return schur_.minimum_norm(); }

 private:
  static constexpr int kReduced = 13;  // 9 wrenches, 3 pose, t
  std::shared_ptr<const Manipulator> manipulator_;  // owns the chains the eliminations read
  ForwardLayout layout_;
  std::array<LimbKinematics, kNumLimbs> kin_;  // what the eliminations read
  std::array<LimbElimination, kNumLimbs> elimination_;
  std::array<Eigen::Matrix3d, kNumLimbs> closure_tip_;  // dc_j / d(spatial tip twist)
  // T_j^-1 [-J_p^T, g_t's joint rows]: the joints' response to F_j and t.
  std::array<Eigen::Matrix<double, Eigen::Dynamic, 4>, kNumLimbs> response_;
  Eigen::VectorXd border_joints_;  // c's joint entries
  SignedFactor schur_;
};

}  // namespace ppcm
