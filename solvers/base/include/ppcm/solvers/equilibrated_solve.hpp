// A square linear solve that first equilibrates rows and columns (the
// forward Jacobian mixes N m/rad bending with ~1e8 N/m axial stiffness and
// metre-sized closure rows, so its raw condition number says little), then
// takes LU where the scaled matrix is regular and the minimum-norm
// least-squares solution (complete orthogonal decomposition) where it is not.
#pragma once

#include <array>
#include <cmath>
#include <type_traits>

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/QR>

#include "ppcm/solvers/newton.hpp"

namespace ppcm {

// Unblocked LU with partial pivoting for small fixed sizes (the 12 x 12 and
// 27 x 27 reduced systems): Eigen's PartialPivLU splits sizes above 16 into
// blocks whose updates go through its general matrix product, which at
// 27 x 27 cost more than the arithmetic.
template <int N>
class SmallLu {
 public:
  using Matrix = Eigen::Matrix<double, N, N>;
  using Vector = Eigen::Matrix<double, N, 1>;

  void compute(const Matrix& A) {
    lu_ = A;
    for (int k = 0; k < N; ++k) {
      int p = k;
      double largest = std::abs(lu_(k, k));
      for (int i = k + 1; i < N; ++i) {
        const double v = std::abs(lu_(i, k));
        if (v > largest) {
          largest = v;
          p = i;
        }
      }
      perm_[k] = p;
      if (p != k)
        for (int j = 0; j < N; ++j) std::swap(lu_(k, j), lu_(p, j));
      const double pivot = lu_(k, k);
      if (pivot == 0.0) continue;  // singular: the pivot ratio says so
      for (int i = k + 1; i < N; ++i) lu_(i, k) /= pivot;
      for (int j = k + 1; j < N; ++j) {
        const double u = lu_(k, j);
        if (u == 0.0) continue;  // the KKT systems are half zeros
        for (int i = k + 1; i < N; ++i) lu_(i, j) -= lu_(i, k) * u;
      }
    }
  }
  // min |u_ii| / max |u_ii|: 0 for an exactly singular matrix.
  double pivot_ratio() const {
    const auto d = lu_.diagonal().cwiseAbs();
    return d.maxCoeff() > 0 ? d.minCoeff() / d.maxCoeff() : 0.0;
  }
  Vector solve(const Vector& b) const { return solve<1>(b); }
  // A^-1 B for several right-hand sides at once: the substitutions run on
  // B's rows, so the columns go together (D_j^-1 P_j of the arrowhead
  // solve took three vector solves, a fifth of its factorisation).
  template <int Cols>
  Eigen::Matrix<double, N, Cols> solve(Eigen::Matrix<double, N, Cols> B) const {
    for (int k = 0; k < N; ++k)
      if (perm_[k] != k) B.row(k).swap(B.row(perm_[k]));
    for (int i = 1; i < N; ++i)
      for (int k = 0; k < i; ++k) B.row(i) -= lu_(i, k) * B.row(k);
    for (int i = N - 1; i >= 0; --i) {
      for (int k = i + 1; k < N; ++k) B.row(i) -= lu_(i, k) * B.row(k);
      B.row(i) /= lu_(i, i);
    }
    return B;
  }

 private:
  Matrix lu_;
  std::array<int, N> perm_{};
};

// The rcond estimate costs several triangular solves, as much as the LU
// of a 12 x 12. For the small fixed-size systems of the structured
// solvers it is skipped where U's pivots already show the (equilibrated)
// matrix far from singular: a pivot ratio above 1e-3, nine orders above
// the singular_rcond of 1e-12 that decides. (The ratio is no rigorous
// bound on the condition number: contrived, Kahan-like triangular factors
// can hide more. The row- and column-equilibrated Newton systems of 12
// and 27 unknowns here are not of that kind.) Below it, and for dense
// systems always, Eigen's LU and its estimate decide.
inline constexpr double kClearlyRegularPivotRatio = 1e-3;

// Row and column equilibration: diag(row) A diag(col) with unit largest
// entries. A zero row or column (e.g. no load, no coupling) keeps the scale 1.
template <typename Matrix>
struct Equilibration {
  using Vector = Eigen::Matrix<double, Matrix::RowsAtCompileTime, 1>;
  Vector row, col;
  // Sets the scales and writes the scaled matrix (into its own storage).
  void apply(const Matrix& A, Matrix* scaled) {
    const auto inv = [](double v) { return v > 0 ? 1.0 / v : 1.0; };
    row = A.cwiseAbs().rowwise().maxCoeff().unaryExpr(inv);
    *scaled = row.asDiagonal() * A;
    col = scaled->cwiseAbs().colwise().maxCoeff().transpose().unaryExpr(inv);
    *scaled = *scaled * col.asDiagonal();
  }
};

// A x = b for a small fixed-size A, equilibrated and factored once, then
// solved for several right-hand sides. `compute` returns the equilibrated
// pivot ratio (0: exactly singular); what it must exceed is the caller's.
template <int N>
class SmallEquilibratedLu {
 public:
  using Vector = Eigen::Matrix<double, N, 1>;
  double compute(const Eigen::Matrix<double, N, N>& A) {
    Eigen::Matrix<double, N, N> scaled;
    eq_.apply(A, &scaled);
    lu_.compute(scaled);
    return lu_.pivot_ratio();
  }
  Vector solve(const Vector& b) const { return solve<1>(b); }
  template <int Cols>
  Eigen::Matrix<double, N, Cols> solve(const Eigen::Matrix<double, N, Cols>& B) const {
    return eq_.col.asDiagonal() * lu_.solve(Eigen::Matrix<double, N, Cols>(eq_.row.asDiagonal() * B));
  }

 private:
  Equilibration<Eigen::Matrix<double, N, N>> eq_;
  SmallLu<N> lu_;
};

template <typename Matrix>
class EquilibratedSolve {
 public:
  using Vector = Eigen::Matrix<double, Matrix::RowsAtCompileTime, 1>;

  // Solves A x = b; fills info (minimum_norm, predicted merit 1/2 |A x - b|^2).
  void solve(const Matrix& A, const Vector& b, double singular_rcond, Vector* x, NewtonStep* info) {
    eq_.apply(A, &scaled_);
    rhs_ = eq_.row.cwiseProduct(b);
    if constexpr (kFixed) {
      small_.compute(scaled_);
      if (small_.pivot_ratio() > kClearlyRegular) {
        *x = eq_.col.cwiseProduct(small_.solve(rhs_));
        info->minimum_norm = false;
        info->predicted_merit = 0.0;
        return;
      }
    }
    lu_.compute(scaled_);
    if (lu_.rcond() > singular_rcond) {
      *x = eq_.col.cwiseProduct(lu_.solve(rhs_));
      info->minimum_norm = false;
      info->predicted_merit = 0.0;
      return;
    }
    cod_.setThreshold(singular_rcond);
    cod_.compute(scaled_);
    *x = eq_.col.cwiseProduct(cod_.solve(rhs_));
    info->minimum_norm = true;
    info->predicted_merit = 0.5 * (A * *x - b).squaredNorm();
  }

 private:
  static constexpr bool kFixed = Matrix::RowsAtCompileTime != Eigen::Dynamic;
  static constexpr double kClearlyRegular = kClearlyRegularPivotRatio;
  struct NoSmallLu {};
  std::conditional_t<kFixed, SmallLu<(kFixed ? Matrix::RowsAtCompileTime : 1)>, NoSmallLu> small_;

  Equilibration<Matrix> eq_;
  Vector rhs_;
  Matrix scaled_;
  Eigen::PartialPivLU<Matrix> lu_;
  Eigen::CompleteOrthogonalDecomposition<Matrix> cod_;
};

}  // namespace ppcm
