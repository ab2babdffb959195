// Newton on the forward equilibrium with its structure exploited: the limbs
// couple only through the 12 wrench and pose unknowns. Each limb's joint
// block K_p - K_J is lower triangular and K_J is semi-separable
// (K_J(i,k) = omega_k a_i - omega_i a_k), so eliminating a limb's joints is a
// forward substitution with running sums: O(n) per limb. What remains is a
// 12 x 12 system in (F_1, F_2, F_3, pose). An iteration costs O(n).
#pragma once

#include <Eigen/Core>

#include "ppcm/solvers/equilibrated_solve.hpp"
#include "limb_elimination.hpp"

#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/solvers/newton.hpp"

namespace ppcm {

class StructuredForwardSystem final : public NewtonSystem {
 public:
  StructuredForwardSystem(const ForwardEquilibrium& problem, double singular_rcond);
  int num_unknowns() const override { return problem_.layout().size(); }
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd* r) override {
    return problem_.evaluate(x, r, nullptr, data_);
  }
  bool step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx, NewtonStep* info) override;

 private:
  const ForwardEquilibrium& problem_;
  double singular_rcond_;
  ForwardData data_;
  std::array<LimbElimination, kNumLimbs> elimination_;
  std::array<Eigen::Matrix<double, Eigen::Dynamic, 3>, kNumLimbs> X_;  // (K_p - K_J)^-1 J_p^T
  std::array<Eigen::VectorXd, kNumLimbs> y_;             // (K_p - K_J)^-1 r_theta
  Eigen::Matrix<double, 12, 12> A_;
  Eigen::Matrix<double, 12, 1> b_;
  EquilibratedSolve<Eigen::Matrix<double, 12, 12>> reduced_solve_;
};

}  // namespace ppcm
