#include "ppcm/problems/chain_hessian.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>

namespace ppcm {

void SemiseparableMatrix::multiply(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> y,
                                   double shift) const {
  // y_i = (D_i - shift) x_i + u_i . sum_{k<i} w_k x_k + w_i . sum_{k>i} u_k x_k.
  const int n = size(), r = rank();
  Eigen::VectorXd acc = Eigen::VectorXd::Zero(r);  // r is tiny; this is the only allocation
  for (int i = 0; i < n; ++i) {
    y(i) = (diagonal(i) - shift) * x(i) + lower_u.col(i).dot(acc);
    acc += lower_w.col(i) * x(i);
  }
  acc.setZero();
  for (int i = n - 1; i >= 0; --i) {
    y(i) += lower_w.col(i).dot(acc);
    acc += lower_u.col(i) * x(i);
  }
}

Eigen::MatrixXd SemiseparableMatrix::dense() const {
  const int n = size();
  Eigen::MatrixXd H(n, n);
  for (int i = 0; i < n; ++i) {
    H(i, i) = diagonal(i);
    for (int k = 0; k < i; ++k) H(i, k) = H(k, i) = lower_u.col(i).dot(lower_w.col(k));
  }
  return H;
}

double SemiseparableMatrix::frobenius_norm() const {
  // sum_{i>k} (u_i . w_k)^2 = sum_i u_i^T (sum_{k<i} w_k w_k^T) u_i.
  const int n = size(), r = rank();
  double off = 0.0;
  if (r == 1) {  // every limb Hessian: scalars, no temporaries (no allocation per joint)
    double q = 0.0;
    for (int i = 0; i < n; ++i) {
      off += lower_u(0, i) * (q * lower_u(0, i));  // as u^T (Q u) below
      q += lower_w(0, i) * lower_w(0, i);
    }
    return std::sqrt(diagonal.squaredNorm() + 2 * std::max(off, 0.0));
  }
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(r, r);
  for (int i = 0; i < n; ++i) {
    off += lower_u.col(i).dot(Q * lower_u.col(i));
    Q += lower_w.col(i) * lower_w.col(i).transpose();
  }
  return std::sqrt(diagonal.squaredNorm() + 2 * std::max(off, 0.0));
}

void limb_hessian_generators(const LimbKinematics& kin, const Eigen::Vector2d& f,
                             const Eigen::VectorXd& stiffness, double sigma, SemiseparableMatrix* H) {
  // limb_tip_force_hessian: f . d^2 p_tip/(d theta_e d theta_l) = omega_e (a_l - omega_l b),
  // a_l = f . perp(v_l), b = f . p_tip, e <= l. The block is sigma K - that.
  const auto& J = kin.spatial_jacobian;
  const int np = static_cast<int>(stiffness.size());
  const int first = static_cast<int>(J.cols()) - np;
  H->resize(np, 1);
  const double b = f.dot(kin.tip.t);
  for (int i = 0; i < np; ++i) {
    const int c = first + i;
    const double omega = J(2, c);
    const double a = f.dot(se2::perp(J.col(c).head<2>()));
    const double cl = a - omega * b;
    H->diagonal(i) = sigma * stiffness(i) - omega * cl;
    H->lower_u(0, i) = cl;
    H->lower_w(0, i) = -omega;
  }
}

void SemiseparableLdlt::resize(int n, int r) {
  pivots_.resize(n);
  gains_.resize(r, n);
  P_.resize(r, r);
  s_.resize(r);
  t_.resize(r);
}

bool SemiseparableLdlt::factorize(const SemiseparableMatrix& H, double shift) {
  const int n = H.size();
  if (pivots_.size() != n || gains_.rows() != H.rank()) resize(n, H.rank());
  matrix_ = &H;
  negative_ = 0;
  ok_ = true;
  P_.setZero();
  if (H.rank() == 1) return factorize_rank_one(H, shift);
  for (int k = 0; k < n; ++k) {
    const auto u = H.lower_u.col(k);
    s_.noalias() = P_ * u;  // P_k u_k
    const double Dk = H.diagonal(k) - shift, uPu = u.dot(s_);
    const double d = Dk - uPu;
    if (!(std::abs(d) > kPivotTolerance * (std::abs(Dk) + std::abs(uPu)))) {
      ok_ = false;
      pivots_(k) = d;
      return false;
    }
    pivots_(k) = d;
    negative_ += d < 0;
    auto g = gains_.col(k);
    g = (H.lower_w.col(k) - s_) / d;
    P_.noalias() += (d * g) * g.transpose();
  }
  return true;
}

bool SemiseparableLdlt::factorize_rank_one(const SemiseparableMatrix& H, double shift) {
  const int n = H.size();
  const double* D = H.diagonal.data();
  const double* u = H.lower_u.data();
  const double* w = H.lower_w.data();
  double* g = gains_.data();
  double* piv = pivots_.data();
  double P = 0.0;
  for (int k = 0; k < n; ++k) {
    const double Dk = D[k] - shift, uP = P * u[k], uPu = uP * u[k];
    const double d = Dk - uPu;
    piv[k] = d;
    if (!(std::abs(d) > kPivotTolerance * (std::abs(Dk) + std::abs(uPu)))) {
      ok_ = false;
      return false;
    }
    negative_ += d < 0;
    g[k] = (w[k] - uP) / d;
    P += d * g[k] * g[k];
  }
  P_(0, 0) = P;
  return true;
}

void SemiseparableLdlt::solve_in_place(Eigen::Ref<Eigen::VectorXd> x) const {
  const SemiseparableMatrix& H = *matrix_;
  const int n = H.size();
  // L y = b: y_i = b_i - u_i . sum_{k<i} g_k y_k; then D; then L^T.
  if (H.rank() == 1) {  // the limbs' case, without Eigen's dynamic-size overhead
    const double* u = H.lower_u.data();
    const double* g = gains_.data();
    const double* d = pivots_.data();
    double s1 = 0.0;
    for (int i = 0; i < n; ++i) {
      x(i) -= u[i] * s1;
      s1 += g[i] * x(i);
    }
    double t1 = 0.0;
    for (int k = n - 1; k >= 0; --k) {
      x(k) = x(k) / d[k] - g[k] * t1;
      t1 += u[k] * x(k);
    }
    return;
  }
  Eigen::VectorXd& s = s_;
  Eigen::VectorXd& t = t_;
  s.setZero();
  for (int i = 0; i < n; ++i) {
    x(i) -= H.lower_u.col(i).dot(s);
    s += gains_.col(i) * x(i);
  }
  x.array() /= pivots_.array();
  // L^T x = z: x_k = z_k - g_k . sum_{i>k} u_i x_i.
  t.setZero();
  for (int k = n - 1; k >= 0; --k) {
    x(k) -= gains_.col(k).dot(t);
    t += H.lower_u.col(k) * x(k);
  }
}

bool tip_held_solve(const SemiseparableMatrix& H, const Eigen::Matrix<double, 3, Eigen::Dynamic>& A, double shift,
                    SemiseparableLdlt* ldlt, Eigen::Matrix<double, Eigen::Dynamic, 3>* X, Eigen::Matrix3d* M) {
  if (!ldlt->factorize(H, shift)) return false;
  *X = A.transpose();
  for (int c = 0; c < 3; ++c) ldlt->solve_in_place(X->col(c));
  *M = A * *X;
  *M = 0.5 * (*M + M->transpose()).eval();
  return true;
}

int structured_rank(const Eigen::Matrix<double, 3, Eigen::Dynamic>& A, Eigen::Matrix3d* U, double straight_ratio) {
  *U = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d gram = A * A.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(gram);
  const Eigen::Vector3d ge = eig.eigenvalues();
  if (!(ge(2) > 0)) return 0;
  if (ge(0) > kStructuredRankRatio * kStructuredRankRatio * ge(2)) return 3;
  if (!(ge(1) > kStructuredRankRatio * kStructuredRankRatio * ge(2))) return 0;
  // sigma_3 from the Gram matrix carries its round-off (sqrt(eps) sigma_1):
  // the unmoved direction's own row says whether it is zero.
  const Eigen::Vector3d u3 = eig.eigenvectors().col(0);
  double row_squared = 0.0;  // |u_3^T A|^2, without an O(n) temporary
  for (int i = 0; i < A.cols(); ++i) row_squared += std::pow(u3.dot(A.col(i)), 2);
  if (!(std::sqrt(row_squared) <= straight_ratio * std::sqrt(ge(2)))) return 0;
  U->row(0) = eig.eigenvectors().col(2).transpose();
  U->row(1) = eig.eigenvectors().col(1).transpose();
  U->row(2) = u3.transpose();
  return 2;
}

}  // namespace ppcm
