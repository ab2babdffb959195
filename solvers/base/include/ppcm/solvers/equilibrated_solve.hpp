// A square linear solve that first equilibrates rows and columns (the
// forward Jacobian mixes N m/rad bending with ~1e8 N/m axial stiffness and
// metre-sized closure rows, so its raw condition number says little), then
// takes LU where the scaled matrix is regular and the minimum-norm
// least-squares solution (complete orthogonal decomposition) where it is not.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/QR>

#include "ppcm/solvers/newton.hpp"

namespace ppcm {

template <typename Matrix>
class EquilibratedSolve {
 public:
  using Vector = Eigen::Matrix<double, Matrix::RowsAtCompileTime, 1>;

  // Solves A x = b; fills info (minimum_norm, predicted merit 1/2 |A x - b|^2).
  void solve(const Matrix& A, const Vector& b, double singular_rcond, Vector* x, NewtonStep* info) {
    // A zero row or column (e.g. no load, no coupling) keeps the scale 1.
    row_ = A.cwiseAbs().rowwise().maxCoeff().unaryExpr([](double v) { return v > 0 ? 1.0 / v : 1.0; });
    scaled_ = row_.asDiagonal() * A;
    col_ = scaled_.cwiseAbs().colwise().maxCoeff().transpose().unaryExpr([](double v) { return v > 0 ? 1.0 / v : 1.0; });
    scaled_ = scaled_ * col_.asDiagonal();
    rhs_ = row_.cwiseProduct(b);
    lu_.compute(scaled_);
    if (clearly_regular() || lu_.rcond() > singular_rcond) {
      *x = col_.cwiseProduct(lu_.solve(rhs_));
      info->minimum_norm = false;
      info->predicted_merit = 0.0;
      return;
    }
    cod_.setThreshold(singular_rcond);
    cod_.compute(scaled_);
    *x = col_.cwiseProduct(cod_.solve(rhs_));
    info->minimum_norm = true;
    info->predicted_merit = 0.5 * (A * *x - b).squaredNorm();
  }

 private:
  // The rcond estimate costs several triangular solves, as much as the LU
  // of a 12 x 12. For the small fixed-size systems of the structured
  // solvers it is skipped where U's pivots already show the (equilibrated)
  // matrix far from singular: a pivot ratio above 1e-3, nine orders above
  // the singular_rcond of 1e-12 that decides. (The ratio is no rigorous
  // bound on the condition number: contrived, Kahan-like triangular factors
  // can hide more. The row- and column-equilibrated Newton systems of 12
  // and 27 unknowns here are not of that kind.) Dense systems always
  // estimate.
  bool clearly_regular() const {
    if constexpr (Matrix::RowsAtCompileTime == Eigen::Dynamic) {
      return false;
    } else {
      const auto d = lu_.matrixLU().diagonal().cwiseAbs();
      return d.minCoeff() > 1e-3 * d.maxCoeff();
    }
  }

  Vector row_, col_, rhs_;
  Matrix scaled_;
  Eigen::PartialPivLU<Matrix> lu_;
  Eigen::CompleteOrthogonalDecomposition<Matrix> cod_;
};

}  // namespace ppcm
