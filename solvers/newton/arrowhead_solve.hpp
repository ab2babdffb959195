// The structured forward step's reduced system in (F_1, F_2, F_3, pose) is
// block-arrowhead with 3 x 3 blocks:
//   [ D_1          P_1 ] [F_1 ]   [b_1]
//   [      D_2     P_2 ] [F_2 ] = [b_2]
//   [           D_3 P_3] [F_3 ]   [b_3]
//   [ C_1 C_2 C_3  E   ] [pose]   [b_p]
// (D_j: limb j's closure against its tip wrench; P_j: against the pose;
// C_j, E: the platform's balance, or 0 and I for a held pose). Block
// elimination solves it with four 3 x 3 LUs, against a 12 x 12 LU (the
// largest part of a step's linear algebra once the limbs are eliminated):
//   S = E - sum_j C_j D_j^-1 P_j,   S pose = b_p - sum_j C_j D_j^-1 b_j,
//   F_j = D_j^-1 (b_j - P_j pose).
// There is no pivoting across blocks, and the D_j are ill-conditioned (a
// strip is far stiffer along itself than across: equilibrated pivot ratios
// of 1e-4 to 1e-6 at n = 20), so the elimination's backward error grows as
// eps cond(D_j), to 1e-11 and more. The answer is therefore refined
// (iterative refinement with the same factors, at most twice) and accepted
// only where its componentwise backward error
//   max_i |A x - b|_i / (|A| |x| + |b|)_i <= kBackwardError = 1e-12,
// i.e. it solves a system within 1e-12 of A and b in every entry: as good
// as the 12 x 12 LU's for a Newton step. Over the forward benchmarks'
// solves (n = 5..640, warm and from home) the first answer already met it
// (at most 9e-13, typically 1e-15). Where a limb block is singular
// (straight inextensible strips: D_j along the strip), the Schur complement
// is not clearly regular (near a fold or a branch point: A itself nearly
// singular), or the refinement does not reach the bound, `solve` returns
// false and the caller takes the 12 x 12 solve.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Core>

#include "ppcm/core/model.hpp"
#include "ppcm/solvers/equilibrated_solve.hpp"

namespace ppcm {

class ArrowheadSolve {
 public:
  using Matrix = Eigen::Matrix<double, 12, 12>;
  using Vector = Eigen::Matrix<double, 12, 1>;
  static constexpr double kBackwardError = 1e-12;
  // Below this equilibrated pivot ratio a limb block is taken as singular.
  static constexpr double kSingularBlock = 1e-12;
  // The Schur complement S decides whether A is regular (A is singular
  // exactly where S is, the D_j being regular), but S carries the D_j's
  // rounding (eps cond(D_j), ~1e-11 relative): a singular S comes out with
  // a pivot ratio of that size, and a small backward error does not show
  // it. So S must be clearly regular, as EquilibratedSolve asks of its
  // shortcut; elsewhere the 12 x 12 solve and its rcond estimate decide
  // (and take the minimum-norm step where A is singular).
  static constexpr double kRegularSchur = kClearlyRegularPivotRatio;

  // x = A^-1 b; false where the block elimination is not accurate (then x
  // holds no answer). A's blocks off the arrowhead are not read (they are
  // zero) except by the backward-error check.
  bool solve(const Matrix& A, const Vector& b, Vector* x) {
    if (!factor(A)) return false;
    *x = apply(A, b);
    // Iterative refinement with the same factors: each pass multiplies the
    // error by about the backward error's size, so one or two bring an
    // ill-conditioned D_j's 1e-11 down to round-off.
    for (int pass = 0;; ++pass) {
      const double omega = componentwise_backward_error(A, b, *x);
      if (omega <= kBackwardError) return true;
      if (pass == kRefinements || !(omega < 1e-3)) return false;
      *x += apply(A, b - A.lazyProduct(*x));
    }
  }

  // max_i |A x - b|_i / (|A| |x| + |b|)_i (rows with a zero denominator
  // are exact); NaN where x is not finite.
  static double componentwise_backward_error(const Matrix& A, const Vector& b, const Vector& x) {
    // lazyProduct: a 12 x 12 product is too small for GEMV's set-up.
    const Vector residual = (A.lazyProduct(x) - b).cwiseAbs();
    const Vector scale = A.cwiseAbs().lazyProduct(x.cwiseAbs()) + b.cwiseAbs();
    double worst = 0.0;
    for (int i = 0; i < 12; ++i) {
      if (!std::isfinite(residual(i))) return NAN;
      if (scale(i) > 0) worst = std::max(worst, residual(i) / scale(i));
    }
    return worst;
  }

 private:
  // LU with partial pivoting on each equilibrated block: the cofactor
  // inverse is cheaper but leaves backward errors of 1e-11 on these blocks.
  static constexpr int kRefinements = 2;

  // The LUs of D_j and S, and D_j^-1 P_j; false where a block is singular.
  bool factor(const Matrix& A) {
    Eigen::Matrix3d S = A.block<3, 3>(9, 9);
    for (int j = 0; j < kNumLimbs; ++j) {
      if (!(D_[j].compute(A.block<3, 3>(3 * j, 3 * j)) > kSingularBlock)) return false;
      DinvP_[j] = D_[j].solve(Eigen::Matrix3d(A.block<3, 3>(3 * j, 9)));
      S.noalias() -= A.block<3, 3>(9, 3 * j) * DinvP_[j];
    }
    return S_.compute(S) > kRegularSchur;
  }
  // A^-1 b by the factors.
  Vector apply(const Matrix& A, const Vector& b) const {
    std::array<Eigen::Vector3d, kNumLimbs> Dinvb;
    Eigen::Vector3d rhs = b.segment<3>(9);
    for (int j = 0; j < kNumLimbs; ++j) {
      Dinvb[j] = D_[j].solve(b.segment<3>(3 * j));
      rhs.noalias() -= A.block<3, 3>(9, 3 * j) * Dinvb[j];
    }
    const Eigen::Vector3d pose = S_.solve(rhs);
    Vector x;
    for (int j = 0; j < kNumLimbs; ++j) x.segment<3>(3 * j) = Dinvb[j] - DinvP_[j] * pose;
    x.segment<3>(9) = pose;
    return x;
  }

  std::array<SmallEquilibratedLu<3>, kNumLimbs> D_;
  SmallEquilibratedLu<3> S_;
  std::array<Eigen::Matrix3d, kNumLimbs> DinvP_;
};

}  // namespace ppcm
