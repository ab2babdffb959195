// Eliminating one limb's passive joints from the linearised equilibrium.
// The joint block K_p - K_J of the Newton matrix is lower triangular (the
// axis of joint i moves only with the joints before it) and K_J is
// semi-separable, K_J(i,k) = omega_k a_i - omega_i a_k with a = f . perp(v),
// so a solve is one forward substitution with two running sums: O(n).
// Used by the structured forward Newton, the inverse Gauss-Newton and the
// continuation's bordered factor (solvers/drive/src/bordered_factor.hpp).
#pragma once

#include <cstddef>
#include <type_traits>

#include <Eigen/Core>

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/limb_kinematics.hpp"

namespace ppcm {

class LimbElimination {
 public:
  // At the limb's kinematics and its spatial tip wrench F.
  void prepare(const LimbChain& chain, const LimbKinematics& kin, const Eigen::Vector3d& F);
  // B <- (K_p - K_J)^-1 B over the passive joints, every column in one pass
  // (the substitution's running sums are rows of B's width).
  template <typename Derived>
  void solve(Eigen::MatrixBase<Derived>& B) const;
  template <typename Derived>
  void solve(Eigen::MatrixBase<Derived>&& B) const {
    solve(B);
  }
  // The same, and P (3 x B's width) <- J_p B with J_p the passive columns
  // of the spatial Jacobian, summed in the same pass: its last row is the
  // substitution's own running sum of omega y (a separate 3 x np product
  // read B again: 5 % of a warm forward solve at n = 20). Used by the
  // forward step, the inverse Gauss-Newton and the bordered factor.
  template <typename Derived, typename DerivedP>
  void solve_and_project(Eigen::MatrixBase<Derived>& B, Eigen::MatrixBase<DerivedP>& P) const;
  // out (np x 2) <- K_J's block of passive rows and actuated columns
  // (q, psi): how the joint torques J_p^T F change with the inputs.
  template <typename Derived>
  void input_coupling(Eigen::MatrixBase<Derived>&& out) const;

 private:
  // The substitution of solve; *P <- J_p B on the way, unless P is
  // nullptr (a std::nullptr_t: no projection arithmetic).
  template <typename Derived, typename Projection>
  void substitute(Eigen::MatrixBase<Derived>& B, Projection P) const;

  const LimbChain* chain_ = nullptr;
  const LimbKinematics* kin_ = nullptr;
  Eigen::VectorXd a_;  // f . perp(v_i) for every joint of the chain
};

template <typename Derived>
void LimbElimination::solve(Eigen::MatrixBase<Derived>& B) const {
  substitute(B, nullptr);
}

template <typename Derived, typename DerivedP>
void LimbElimination::solve_and_project(Eigen::MatrixBase<Derived>& B, Eigen::MatrixBase<DerivedP>& P) const {
  substitute(B, &P);
}

template <typename Derived, typename Projection>
void LimbElimination::substitute(Eigen::MatrixBase<Derived>& B, Projection P) const {
  constexpr bool kProject = !std::is_same_v<Projection, std::nullptr_t>;
  if constexpr (kProject) eigen_assert(P->rows() == 3 && P->cols() == B.cols());
  // k_i y_i - sum_{k<i} (omega_k a_i - omega_i a_k) y_k = b_i, passive k, i only
  using Row = Eigen::Matrix<double, 1, Derived::ColsAtCompileTime, Eigen::RowMajor, 1, Derived::MaxColsAtCompileTime>;
  const auto& J = kin_->spatial_jacobian;
  const Eigen::VectorXd& K = chain_->passive_stiffness;
  const int off = LimbChain::kNumActuated;
  Row sum_omega_y = Row::Zero(B.cols()), sum_a_y = Row::Zero(B.cols());
  Row sum_x_y = Row::Zero(B.cols()), sum_y_y = Row::Zero(B.cols());  // rows 0 and 1 of J_p B (kProject)
  for (Eigen::Index i = 0; i < B.rows(); ++i) {
    const double omega = J(2, off + i), a = a_(off + i);
    const Row y = (B.row(i) + a * sum_omega_y - omega * sum_a_y) * (1.0 / K(i));
    B.row(i) = y;
    sum_omega_y += omega * y;
    sum_a_y += a * y;
    if constexpr (kProject) {
      sum_x_y += J(0, off + i) * y;
      sum_y_y += J(1, off + i) * y;
    }
  }
  if constexpr (kProject) {
    P->row(0) = sum_x_y;
    P->row(1) = sum_y_y;
    P->row(2) = sum_omega_y;
  }
}

template <typename Derived>
void LimbElimination::input_coupling(Eigen::MatrixBase<Derived>&& out) const {
  const auto& J = kin_->spatial_jacobian;
  const int off = LimbChain::kNumActuated;
  for (Eigen::Index i = 0; i < out.rows(); ++i)
    for (int k = 0; k < off; ++k) out(i, k) = J(2, k) * a_(off + i) - J(2, off + i) * a_(k);
}

}  // namespace ppcm
