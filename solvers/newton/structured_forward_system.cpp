#include "structured_forward_system.hpp"

#include "ppcm/core/se2.hpp"

namespace ppcm {

void StructuredNewtonWorkspace::fit(const ForwardEquilibrium& problem) {
  const ForwardLayout& L = problem.layout();
  if (data.kin[0].spatial_jacobian.cols() != problem.chain(0).num_joints()) data = problem.make_data();
  data_x.resize(L.size());
  for (auto& Y : response) Y.resize(L.np, 4);
  data_valid = false;
}

StructuredForwardSystem::StructuredForwardSystem(const ForwardEquilibrium& problem, double singular_rcond,
                                                 StructuredNewtonWorkspace& ws)
    : problem_(problem), singular_rcond_(singular_rcond), ws_(ws) {
  ws_.fit(problem_);
}

bool StructuredForwardSystem::residual(const Eigen::VectorXd& x, Eigen::VectorXd* r) {
  ws_.data_valid = problem_.evaluate(x, r, nullptr, ws_.data);
  if (ws_.data_valid) ws_.data_x = x;
  return ws_.data_valid;
}

bool StructuredForwardSystem::step(const Eigen::VectorXd& x, const Eigen::VectorXd& r, Eigen::VectorXd* dx,
                                   NewtonStep* info) {
  const ForwardLayout& L = problem_.layout();
  const int np = L.np;
  ForwardData& data = ws_.data;
  // The kinematics at x, unless the last residual was evaluated there.
  if (!(ws_.data_valid && ws_.data_x == x)) {
    ws_.data_valid = false;
    if (!problem_.evaluate(x, nullptr, nullptr, data)) return false;
  }
  auto& A = ws_.A;
  auto& b = ws_.b;
  A.setZero();
  for (int j = 0; j < kNumLimbs; ++j) {
    auto& Y = ws_.response[j];
    ws_.elimination[j].prepare(problem_.chain(j), data.kin[j], x.segment<3>(L.wrench(j)));
    Y.leftCols<3>() = data.kin[j].spatial_jacobian.rightCols(np).transpose();
    Y.col(3) = r.segment(L.joint_row(j), np);
    // closure_j: Ctheta (X dF - y) + CP dpose = -r_c, with Ctheta = J_closure_tip Jp.
    Eigen::Matrix<double, 3, 4> JpY;
    ws_.elimination[j].solve_and_project(Y, JpY);
    A.block<3, 3>(3 * j, 3 * j) = data.J_closure_tip[j] * JpY.leftCols<3>();
    A.block<3, 3>(3 * j, 9) = data.J_closure_pose[j];
    b.segment<3>(3 * j) = -r.segment<3>(L.closure_row(j)) + data.J_closure_tip[j] * JpY.col(3);
    if (!problem_.held_pose()) A.block<3, 3>(9, 3 * j) = -Eigen::Matrix3d::Identity();
  }
  // A held pose: platform rows dpose = -(pose - held).
  A.block<3, 3>(9, 9) = problem_.held_pose() ? Eigen::Matrix3d::Identity() : data.J_load_pose;
  b.segment<3>(9) = -r.segment<3>(L.platform_row());

  if (ws_.arrowhead_solve.solve(A, b, &ws_.z)) {
    info->minimum_norm = false;
    info->predicted_merit = 0.0;
  } else {
    ws_.reduced_solve.solve(A, b, singular_rcond_, &ws_.z, info);
  }
  dx->resize(L.size());
  for (int j = 0; j < kNumLimbs; ++j) {
    const auto& Y = ws_.response[j];
    dx->segment<3>(L.wrench(j)) = ws_.z.segment<3>(3 * j);
    // In two statements: as one expression the product took a temporary.
    dx->segment(L.theta(j), np) = -Y.col(3);
    dx->segment(L.theta(j), np).noalias() += Y.leftCols<3>() * ws_.z.segment<3>(3 * j);
  }
  dx->segment<3>(L.pose()) = ws_.z.segment<3>(9);
  return true;
}

}  // namespace ppcm
