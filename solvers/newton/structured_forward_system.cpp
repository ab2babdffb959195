#include "structured_forward_system.hpp"

#include "ppcm/core/se2.hpp"

namespace ppcm {

StructuredForwardSystem::StructuredForwardSystem(const ForwardEquilibrium& problem, double singular_rcond)
    : problem_(problem), singular_rcond_(singular_rcond), data_(problem.make_data()) {
  const int np = problem_.layout().np;
  for (int j = 0; j < kNumLimbs; ++j) {
    X_[j].resize(np, 3);
    y_[j].resize(np);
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
    elimination_[j].prepare(problem_.chain(j), data_.kin[j], F);
    X_[j] = Jp.transpose();
    for (int c = 0; c < 3; ++c) elimination_[j].solve(X_[j].col(c));
    y_[j] = r.segment(L.joint_row(j), np);
    elimination_[j].solve(y_[j]);
    // closure_j: Ctheta (X dF - y) + CP dpose = -r_c, with Ctheta = J_closure_tip Jp.
    const Eigen::Matrix3d JpX = Jp * X_[j];
    A_.block<3, 3>(3 * j, 3 * j) = data_.J_closure_tip[j] * JpX;
    A_.block<3, 3>(3 * j, 9) = data_.J_closure_pose[j];
    b_.segment<3>(3 * j) = -r.segment<3>(L.closure_row(j)) + data_.J_closure_tip[j] * (Jp * y_[j]);
    if (!problem_.held_pose()) A_.block<3, 3>(9, 3 * j) = -Eigen::Matrix3d::Identity();
  }
  // A held pose: platform rows dpose = -(pose - held).
  A_.block<3, 3>(9, 9) = problem_.held_pose() ? Eigen::Matrix3d::Identity() : data_.J_load_pose;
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
