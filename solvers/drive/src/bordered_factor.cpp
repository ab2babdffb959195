#include "bordered_factor.hpp"

namespace ppcm {

void SignedFactor::compute(const Eigen::MatrixXd& A, double singular_rcond) {
  eq_.apply(A, &scaled_);
  lu_.compute(scaled_);
  minimum_norm_ = !(lu_.rcond() > singular_rcond);
  if (minimum_norm_) {
    cod_.setThreshold(singular_rcond);
    cod_.compute(scaled_);
    det_sign_ = 0;
    return;
  }
  // det(A) has the sign of det(scaled) (positive scalings) = det(P) prod U_ii.
  int sign = lu_.permutationP().determinant() > 0 ? 1 : -1;
  const auto d = lu_.matrixLU().diagonal();
  for (Eigen::Index i = 0; i < d.size(); ++i)
    if (d(i) < 0) sign = -sign;
  det_sign_ = sign;
}

Eigen::VectorXd SignedFactor::solve(const Eigen::VectorXd& b) const {
  const Eigen::VectorXd rhs = eq_.row.cwiseProduct(b);
  return eq_.col.cwiseProduct(minimum_norm_ ? Eigen::VectorXd(cod_.solve(rhs)) : Eigen::VectorXd(lu_.solve(rhs)));
}

bool BorderedFactor::compute(const ForwardEquilibrium& problem, const ForwardData& data, const Eigen::VectorXd& x,
                             const Eigen::VectorXd& g_t, const Eigen::VectorXd& row, double singular_rcond) {
  manipulator_ = problem.manipulator();
  layout_ = problem.layout();
  const ForwardLayout& L = layout_;
  const int np = L.np;
  for (int j = 0; j < kNumLimbs; ++j)
    if (!(problem.chain(j).passive_stiffness.minCoeff() > 0)) return false;  // T_j's diagonal
  // Reduced rows: closure 0..8, platform 9..11, border 12; reduced
  // columns: F_1..F_3 0..8, pose 9..11, t 12.
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(kReduced, kReduced);
  border_joints_ = row.head(3 * np);
  for (int j = 0; j < kNumLimbs; ++j) {
    kin_[j] = data.kin[j];
    closure_tip_[j] = data.J_closure_tip[j];
    elimination_[j].prepare(problem.chain(j), kin_[j], x.segment<3>(L.wrench(j)));
    const auto Jp = kin_[j].spatial_jacobian.rightCols(np);
    auto& Y = response_[j];
    Y.resize(np, 4);
    Y.leftCols<3>() = -Jp.transpose();
    Y.col(3) = g_t.segment(L.joint_row(j), np);
    Eigen::Matrix<double, 3, 4> JpY;
    elimination_[j].solve_and_project(Y, JpY);
    // - M_RT T^-1 M_JZ: the closure's rows through the tip twist Jp theta,
    // the border row through its joint entries.
    const Eigen::Matrix<double, 3, 4> closure = closure_tip_[j] * JpY;
    const Eigen::Matrix<double, 1, 4> border = border_joints_.segment(L.theta(j), np).transpose() * Y;
    S.block<3, 3>(3 * j, 3 * j) -= closure.leftCols<3>();
    S.block<3, 1>(3 * j, 12) -= closure.col(3);
    S.block<1, 3>(12, 3 * j) -= border.head<3>();
    S(12, 12) -= border(3);
    // + M_RZ
    S.block<3, 3>(3 * j, 9) += data.J_closure_pose[j];
    if (!problem.held_pose()) S.block<3, 3>(9, 3 * j) -= Eigen::Matrix3d::Identity();
  }
  // The platform rows: the balance F_e(pose) - sum F_j, or pose - held.
  S.block<3, 3>(9, 9) += problem.held_pose() ? Eigen::Matrix3d::Identity() : data.J_load_pose;
  S.block<12, 1>(0, 12) += g_t.head<12>();
  S.row(12) += row.tail(kReduced).transpose();
  if (!S.allFinite()) return false;
  schur_.compute(S, singular_rcond);
  return true;
}

Eigen::VectorXd BorderedFactor::solve(const Eigen::VectorXd& b) const {
  const ForwardLayout& L = layout_;
  const int np = L.np, N = L.size();
  Eigen::VectorXd w(3 * np);  // T^-1 b_J, limb by limb
  Eigen::VectorXd bz(kReduced);
  bz.head<12>() = b.head<12>();
  bz(12) = b(N);
  for (int j = 0; j < kNumLimbs; ++j) {
    auto wj = w.segment(L.theta(j), np);
    wj = b.segment(L.joint_row(j), np);
    elimination_[j].solve(wj);
    bz.segment<3>(3 * j) -= closure_tip_[j] * (kin_[j].spatial_jacobian.rightCols(np) * wj);
    bz(12) -= border_joints_.segment(L.theta(j), np).dot(wj);
  }
  const Eigen::VectorXd z = schur_.solve(bz);
  Eigen::VectorXd y(N + 1);
  for (int j = 0; j < kNumLimbs; ++j) {
    Eigen::Vector4d zj;
    zj << z.segment<3>(3 * j), z(12);
    y.segment(L.theta(j), np) = w.segment(L.theta(j), np) - response_[j] * zj;
  }
  y.segment(L.wrench(0), kReduced) = z;  // wrenches, pose, t: the last 13
  return y;
}

}  // namespace ppcm
