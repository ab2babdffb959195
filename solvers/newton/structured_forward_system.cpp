#include "structured_forward_system.hpp"

#include "ppcm/core/se2.hpp"

namespace ppcm {

StructuredForwardSystem::StructuredForwardSystem(const ForwardEquilibrium& problem, double singular_rcond)
    : problem_(problem), singular_rcond_(singular_rcond), data_(problem.make_data()) {
  const int np = problem_.layout().np;
  a_.resize(np);
  for (int j = 0; j < kNumLimbs; ++j) {
    X_[j].resize(np, 3);
    y_[j].resize(np);
  }
}

void StructuredForwardSystem::solve_joint_block(int j, Eigen::Ref<Eigen::VectorXd> b) const {
  // k_i y_i - sum_{k<i} (omega_k a_i - omega_i a_k) y_k = b_i
  const auto& J = data_.kin[j].spatial_jacobian;
  const Eigen::VectorXd& K = problem_.chain(j).passive_stiffness;
  const int off = LimbChain::kNumActuated;
  double sum_omega_y = 0.0, sum_a_y = 0.0;
  for (int i = 0; i < b.size(); ++i) {
    const double omega = J(2, off + i);
    const double y = (b(i) + a_(i) * sum_omega_y - omega * sum_a_y) / K(i);
    b(i) = y;
    sum_omega_y += omega * y;
    sum_a_y += a_(i) * y;
  }
}

bool StructuredForwardSystem::step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx,
                                   NewtonStep* info) {
  const ForwardLayout& L = problem_.layout();
  const int np = L.np;
  if (!problem_.evaluate(x, nullptr, nullptr, data_)) return false;  // kinematics at x
  A_.setZero();
  for (int j = 0; j < kNumLimbs; ++j) {
    const Eigen::Vector3d F = x.segment<3>(L.wrench(j));
    const auto Jp = data_.kin[j].spatial_jacobian.rightCols(np);
    for (int i = 0; i < np; ++i) a_(i) = F.head<2>().dot(se2::perp(Jp.col(i).head<2>()));
    X_[j] = Jp.transpose();
    for (int c = 0; c < 3; ++c) solve_joint_block(j, X_[j].col(c));
    y_[j] = r.segment(L.joint_row(j), np);
    solve_joint_block(j, y_[j]);
    // closure_j: Ctheta (X dF - y) + CP dpose = -r_c, with Ctheta = J_closure_tip Jp.
    const Eigen::Matrix3d JpX = Jp * X_[j];
    A_.block<3, 3>(3 * j, 3 * j) = data_.J_closure_tip[j] * JpX;
    A_.block<3, 3>(3 * j, 9) = data_.J_closure_pose[j];
    b_.segment<3>(3 * j) = -r.segment<3>(L.closure_row(j)) + data_.J_closure_tip[j] * (Jp * y_[j]);
    A_.block<3, 3>(9, 3 * j) = -Eigen::Matrix3d::Identity();
  }
  A_.block<3, 3>(9, 9) = data_.J_load_pose;
  b_.segment<3>(9) = -r.segment<3>(L.platform_row());

  Eigen::Matrix<double, 12, 1> z;
  reduced_solve_.solve(A_, b_, singular_rcond_, &z, info);
  dx->resize(L.size());
  for (int j = 0; j < kNumLimbs; ++j) {
    dx->segment<3>(L.wrench(j)) = z.segment<3>(3 * j);
    dx->segment(L.theta(j), np) = X_[j] * z.segment<3>(3 * j) - y_[j];
  }
  dx->segment<3>(L.pose()) = z.segment<3>(9);
  return true;
}

}  // namespace ppcm
