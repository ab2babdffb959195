// The Lagrangian Hessian of one limb's passive joints as a structured
// matrix, and its LDL^T in O(n r^2) (issue 11, item 2).
//
// For a serial chain, with the tip wrench held, the Hessian block is
//   H(e, l) = k_e delta_el - omega_e c_l        (e <= l, symmetric),
//   c_l = f . (perp(v_l) - omega_l p_tip)       (EnergyEquilibrium::hessian_limb_block),
// so its strictly lower part is H(i, k) = c_i (-omega_k), i > k: a product of
// a quantity of the later joint and one of the earlier. Such a matrix is
// "diagonal plus semi-separable":
//   H = diag(D) + tril(U W^T, -1) + triu(W U^T, 1),   U, W: n x r,
// with generator rank r = 1 for a tip force. The LDL^T without pivoting then
// has a unit lower factor of the same form, L(i, k) = u_i^T g_k (k < i):
//   P_0 = 0;  d_k = D_k - u_k^T P_k u_k;  g_k = (w_k - P_k u_k) / d_k;
//   P_{k+1} = P_k + d_k g_k g_k^T,
// and every solve with it is O(n r). By Sylvester's law of inertia the
// number of negative pivots is the number of negative eigenvalues of H.
//
// Model / data split: SemiseparableMatrix holds the matrix (constants at one
// equilibrium), SemiseparableLdlt the factor at one shift (workspace, sized
// once by resize(), reused without allocation).
#pragma once

#include <Eigen/Core>

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/limb_kinematics.hpp"

namespace ppcm {

struct SemiseparableMatrix {
  Eigen::VectorXd diagonal;  // D (n)
  Eigen::MatrixXd lower_u;   // U^T (r x n): column i is u_i, the later joint's factor
  Eigen::MatrixXd lower_w;   // W^T (r x n): column k is w_k, the earlier joint's factor

  void resize(int n, int r) {
    diagonal.resize(n);
    lower_u.resize(r, n);
    lower_w.resize(r, n);
  }
  int size() const { return static_cast<int>(diagonal.size()); }
  int rank() const { return static_cast<int>(lower_u.rows()); }

  // y = (H - shift I) x, O(n r). y must not alias x.
  void multiply(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> y, double shift = 0.0) const;
  // The dense n x n matrix (tests and the reference path).
  Eigen::MatrixXd dense() const;
  // ||H||_F, O(n r^2): an upper bound of every |eigenvalue|.
  double frobenius_norm() const;
};

// The generators of EnergyEquilibrium::hessian_limb_block(j, lambda_j, sigma)
// from the limb's kinematics (after evaluate_constraints): f the tip force
// (world), stiffness the passive joints' springs. Rank 1, O(n).
void limb_hessian_generators(const LimbKinematics& kin, const Eigen::Vector2d& f,
                             const Eigen::VectorXd& stiffness, double sigma, SemiseparableMatrix* H);

class SemiseparableLdlt {
 public:
  void resize(int n, int r);

  // LDL^T of H - shift I. False where a pivot is tiny against the terms it
  // is the difference of (|d_k| <= kPivotTolerance (|D_k - shift| +
  // |u_k^T P_k u_k|)): without pivoting that pivot is mostly round-off, its
  // sign (the inertia) is not to be trusted, and 1/d_k would blow the later
  // pivots and solves up. The caller then moves the shift or uses a dense
  // method. Allocation-free once resize() matched H.
  bool factorize(const SemiseparableMatrix& H, double shift = 0.0);

  bool ok() const { return ok_; }
  int negative_pivots() const { return negative_; }  // eigenvalues of H - shift I below 0
  const Eigen::VectorXd& pivots() const { return pivots_; }
  // x <- (H - shift I)^-1 x, O(n r). Needs ok().
  void solve_in_place(Eigen::Ref<Eigen::VectorXd> x) const;

  static constexpr double kPivotTolerance = 1e-9;

 private:
  bool factorize_rank_one(const SemiseparableMatrix& H, double shift);

  const SemiseparableMatrix* matrix_ = nullptr;
  Eigen::VectorXd pivots_;  // d (n)
  Eigen::MatrixXd gains_;   // G^T (r x n): column k is g_k
  Eigen::MatrixXd P_;       // r x r running sum
  mutable Eigen::VectorXd s_, t_;  // r: running sums (solve is const but not thread-safe)
  int negative_ = 0;
  bool ok_ = false;
};

// The tip-held system of one limb at a shift s, as the structured analysis
// and the structured compliance gradient both need it: with the LDL^T of
// H - s I (ldlt sized by resize() for H),
//   X = (H - s I)^-1 A^T (n x 3),   M = A X (3 x 3, symmetrised).
// False where the factor is not to be trusted (SemiseparableLdlt::factorize).
bool tip_held_solve(const SemiseparableMatrix& H, const Eigen::Matrix<double, 3, Eigen::Dynamic>& A, double shift,
                    SemiseparableLdlt* ldlt, Eigen::Matrix<double, Eigen::Dynamic, 3>* X, Eigen::Matrix3d* M);

// A limb's closure Jacobian A (3 x n) is of full rank for the structured
// paths where sigma_min(A) / sigma_max(A) > kStructuredRankRatio, from its
// Gram matrix. Below it (straight strips) they leave the limb to the dense
// ones unless it is exactly straight (below): the ratio is far above the
// dense paths' rank tolerance (1e-10), so that both agree on the rank
// (|R_33| / |R_11| >= sigma_3 / sigma_1 for a pivoted QR), and sigma^2
// from the Gram matrix is still accurate there.
constexpr double kStructuredRankRatio = 1e-6;

// The rank of A as the structured analysis takes it, with a rotation U
// (orthogonal 3 x 3) of its rows: 3 where of full rank (above); 2 where one
// direction of the tip is not moved by any joint to round-off (a straight
// strip without axial joints: nothing moves its tip along it), the other
// two clearly (sigma_2 / sigma_1 > kStructuredRankRatio). U's last row is
// then that direction, |u_3^T A| <= kStraightRankRatio |A| (far below the
// dense paths' 1e-10, so that both call the rank 2), and the caller takes
// U A with its last row zeroed. 0 otherwise: the dense paths decide.
// straight_ratio replaces 1e-12 for a caller that takes a nearly straight
// strip as straight (the energy descent, with kStructuredRankRatio: no
// limb is then left to the dense paths but for a rank below 2).
constexpr double kStraightRankRatio = 1e-12;
int structured_rank(const Eigen::Matrix<double, 3, Eigen::Dynamic>& A, Eigen::Matrix3d* U,
                    double straight_ratio = kStraightRankRatio);

}  // namespace ppcm
