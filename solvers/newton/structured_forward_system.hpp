// Newton on the forward equilibrium with its structure exploited: the limbs
// couple only through the 12 wrench and pose unknowns. Each limb's joint
// block K_p - K_J is lower triangular and K_J is semi-separable
// (K_J(i,k) = omega_k a_i - omega_i a_k), so eliminating a limb's joints is a
// forward substitution with running sums: O(n) per limb. What remains is a
// 12 x 12 system in (F_1, F_2, F_3, pose), block-arrowhead: solved by block
// elimination where its blocks are clearly regular (arrowhead_solve.hpp),
// by an equilibrated 12 x 12 LU otherwise. An iteration costs O(n).
//
// The hot path allocates nothing: every buffer lives in a
// StructuredNewtonWorkspace that the backend keeps across solves, and the
// kinematics of the residual just evaluated at x are reused by the step at
// x (the line search's accepted trial point is the next iterate).
#pragma once

#include <array>

#include <Eigen/Core>

#include "arrowhead_solve.hpp"
#include "ppcm/solvers/equilibrated_solve.hpp"
#include "ppcm/problems/limb_elimination.hpp"

#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/solvers/newton.hpp"

namespace ppcm {

struct StructuredNewtonWorkspace {
  ForwardData data;
  Eigen::VectorXd data_x;  // where data holds the kinematics, if data_valid
  bool data_valid = false;
  std::array<LimbElimination, kNumLimbs> elimination;
  // Per limb, (K_p - K_J)^-1 [J_p^T, r_theta]: the joints' response to the
  // tip wrench (3 columns) and to the joint residual (last column).
  // Row-major: the substitution runs down the rows.
  std::array<Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>, kNumLimbs> response;
  Eigen::Matrix<double, 12, 12> A;
  Eigen::Matrix<double, 12, 1> b, z;
  ArrowheadSolve arrowhead_solve;
  EquilibratedSolve<Eigen::Matrix<double, 12, 12>> reduced_solve;  // where the blocks are not clearly regular

  // Sizes the buffers for the problem (allocates only when the size changes)
  // and forgets any kinematics held from another problem.
  void fit(const ForwardEquilibrium& problem);
};

class StructuredForwardSystem final : public NewtonSystem {
 public:
  StructuredForwardSystem(const ForwardEquilibrium& problem, double singular_rcond, StructuredNewtonWorkspace& ws);
  int num_unknowns() const override { return problem_.layout().size(); }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd* r) override;
  bool step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx, NewtonStep* info) override;

 private:
  const ForwardEquilibrium& problem_;
  double singular_rcond_;
  StructuredNewtonWorkspace& ws_;
};

}  // namespace ppcm
