#include "ppcm/problems/forward_equilibrium.hpp"

#include <cmath>

#include "ppcm/problems/limb_elimination.hpp"

namespace ppcm {

using se2::SE2;

namespace {
// Clamp j in the platform frame: the strip arrives along the clamp frame's
// x axis, the platform's +y turned by clamp_angles[j].
SE2 clamp_in_platform(const Model& model, int j) { return {model.attachments[j], M_PI / 2 + model.clamp_angles[j]}; }
}  // namespace

se2::SE2 clamp_frame(const Model& model, int j, const Pose& pose) {
  return se2::compose(SE2{pose.head<2>(), pose(2)}, clamp_in_platform(model, j));
}

Eigen::Matrix3d platform_twist_jacobian(const Pose& pose) {
  // exp(delta) g_P(pose) = g_P(pose + d pose) with delta = T d pose.
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();
  T(0, 2) = pose(1);
  T(1, 2) = -pose(0);
  return T;
}

ForwardEquilibrium::ForwardEquilibrium(std::shared_ptr<const Manipulator> manipulator, const Inputs& inputs,
                                       const Wrench& load)
    : manipulator_(std::move(manipulator)), inputs_(inputs), load_(load) {
  layout_.np = manipulator_->passive_joints_per_limb;
}

ForwardEquilibrium::ForwardEquilibrium(const Model& model, const Inputs& inputs, const Wrench& load)
    : ForwardEquilibrium(make_manipulator(model), inputs, load) {}

ForwardData ForwardEquilibrium::make_data() const {
  ForwardData d;
  const int m = chain(0).num_joints();
  for (int j = 0; j < kNumLimbs; ++j) {
    d.joints[j].resize(m);
    d.kin[j].resize(m);
  }
  // K_J and the inverse's blocks are sized where first needed: a forward
  // residual never uses them, and at n = 640 they would be 30 MB.
  return d;
}

Eigen::Vector3d ForwardEquilibrium::spatial_load(const Pose& pose) const {
  return {load_(0), load_(1), pose(0) * load_(1) - pose(1) * load_(0) + load_(2)};
}

Eigen::MatrixXd ForwardEquilibrium::load_jacobian(const Eigen::VectorXd& x) const {
  // spatial_load = (fx, fy, x fy - y fx + mz) at the pose (x, y, phi).
  const Pose pose = x.segment<3>(layout_.pose());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(layout_.size(), 3);
  if (held_pose_) return J;  // the platform rows are pose - held: no load in them
  J.block<3, 3>(layout_.platform_row(), 0) << 1, 0, 0, 0, 1, 0, -pose(1), pose(0), 1;
  return J;
}

bool ForwardEquilibrium::evaluate_at(const Inputs& inputs, const Eigen::VectorXd& x, Eigen::VectorXd* residual,
                                     Eigen::MatrixXd* jacobian, Eigen::MatrixXd* input_jacobian,
                                     ForwardData& d) const {
  if (!x.allFinite()) return false;
  const ForwardLayout& L = layout_;
  const int np = L.np;
  const Pose pose = x.segment<3>(L.pose());
  const Eigen::Matrix3d T = platform_twist_jacobian(pose);
  const Eigen::Matrix2d R_platform = SE2{pose.head<2>(), pose(2)}.rotation();

  Eigen::Vector3d platform = spatial_load(pose);
  d.J_load_pose.setZero();
  d.J_load_pose(2, 0) = load_(1);
  d.J_load_pose(2, 1) = -load_(0);

  if (residual) residual->resize(L.size());
  if (jacobian) jacobian->setZero(L.size(), L.size());
  if (input_jacobian) input_jacobian->setZero(L.size(), 6);
  for (int j = 0; j < kNumLimbs; ++j) {
    const LimbChain& chain = manipulator_->chains[j];
    d.joints[j](0) = prismatic_input(inputs, j);
    d.joints[j](1) = revolute_input(inputs, j);
    d.joints[j].tail(np) = x.segment(L.theta(j), np);
    limb_forward_kinematics(chain, d.joints[j], &d.kin[j]);

    // E = g_tip clamp^-1 with clamp = P a_j, written out with the platform's
    // rotation taken once: se2's compose, inverse and adjoint would take a
    // sine and cosine each (five per limb and evaluation).
    const SE2& tip = d.kin[j].tip;
    const SE2 a = clamp_in_platform(model(), j);
    const se2::Vec2 clamp_t = pose.head<2>() + R_platform * a.t;
    const double E_angle = tip.angle - (pose(2) + a.angle);
    const Eigen::Matrix2d R_E = SE2{se2::Vec2::Zero(), E_angle}.rotation();
    const SE2 E{tip.t - R_E * clamp_t, E_angle};
    Eigen::Matrix3d J_c_E;
    d.closure[j] = se2::log(E, &J_c_E);
    // Ad(E^-1), E^-1 = (-R_E^T t_E, -angle): [R_E^T, (u_y, -u_x); 0, 1] with u = -R_E^T t_E.
    const se2::Vec2 u = -(R_E.transpose() * E.t);
    Eigen::Matrix3d Ad_E_inv = Eigen::Matrix3d::Identity();
    Ad_E_inv.topLeftCorner<2, 2>() = R_E.transpose();
    Ad_E_inv(0, 2) = u.y();
    Ad_E_inv(1, 2) = -u.x();
    d.J_closure_tip[j] = J_c_E * Ad_E_inv;  // left perturbation of g_tip
    d.J_closure_pose[j] = -J_c_E * T;       // right perturbation of E by -delta

    const Eigen::Vector3d F = x.segment<3>(L.wrench(j));
    platform -= F;
    const auto Jp = d.kin[j].spatial_jacobian.rightCols(np);
    if (residual) {
      residual->segment<3>(L.closure_row(j)) = d.closure[j];
      // In two statements: as one expression the product took a temporary
      // (a heap allocation per limb and evaluation).
      residual->segment(L.joint_row(j), np) = chain.passive_stiffness.cwiseProduct(x.segment(L.theta(j), np));
      residual->segment(L.joint_row(j), np).noalias() -= Jp.transpose() * F;
    }
    if (jacobian || input_jacobian) {
      const int m = chain.num_joints();
      if (d.K_J.rows() != m) d.K_J.resize(m, m);  // once per workspace
      limb_wrench_jacobian(d.kin[j], F, d.K_J);
    }
    if (jacobian) {
      auto& Jm = *jacobian;
      Jm.block(L.closure_row(j), L.theta(j), 3, np) = d.J_closure_tip[j] * Jp;
      Jm.block<3, 3>(L.closure_row(j), L.pose()) = d.J_closure_pose[j];
      Jm.block<3, 3>(L.platform_row(), L.wrench(j)) = -Eigen::Matrix3d::Identity();
      Jm.block(L.joint_row(j), L.theta(j), np, np) = -d.K_J.bottomRightCorner(np, np);
      Jm.block(L.joint_row(j), L.theta(j), np, np).diagonal() += chain.passive_stiffness;
      Jm.block(L.joint_row(j), L.wrench(j), np, 3) = -Jp.transpose();
    }
    if (input_jacobian) {
      // q_j and psi_j are the chain's first two joints: the closure moves with
      // their spatial Jacobian columns, the joint torques with K_J's columns.
      constexpr int na = LimbChain::kNumActuated;
      input_jacobian->block<3, na>(L.closure_row(j), 2 * j) =
          d.J_closure_tip[j] * d.kin[j].spatial_jacobian.leftCols<na>();
      input_jacobian->block(L.joint_row(j), 2 * j, np, na) = -d.K_J.bottomLeftCorner(np, na);
    }
  }
  if (held_pose_) {
    if (residual) residual->segment<3>(L.platform_row()) = pose - *held_pose_;
    if (jacobian) {
      jacobian->block(L.platform_row(), L.wrench(0), 3, 9).setZero();
      jacobian->block<3, 3>(L.platform_row(), L.pose()).setIdentity();
    }
    return residual == nullptr || residual->allFinite();
  }
  if (residual) residual->segment<3>(L.platform_row()) = platform;
  if (jacobian) jacobian->block<3, 3>(L.platform_row(), L.pose()) = d.J_load_pose;
  return residual == nullptr || residual->allFinite();
}

Eigen::VectorXd ForwardEquilibrium::input_derivative(const Eigen::VectorXd& x, const Inputs& du,
                                                     const ForwardData& d) const {
  // The rows of evaluate_at's input_jacobian times du: the closure through
  // the actuated joints' spatial Jacobian columns, the joint torques
  // through K_J's actuated columns; the platform rows do not see the inputs.
  const ForwardLayout& L = layout_;
  constexpr int na = LimbChain::kNumActuated;
  Eigen::VectorXd out = Eigen::VectorXd::Zero(L.size());
  Eigen::Matrix<double, Eigen::Dynamic, na> coupling(L.np, na);
  LimbElimination elimination;
  for (int j = 0; j < kNumLimbs; ++j) {
    const Eigen::Vector2d du_j(prismatic_input(du, j), revolute_input(du, j));
    out.segment<3>(L.closure_row(j)) = d.J_closure_tip[j] * (d.kin[j].spatial_jacobian.leftCols<na>() * du_j);
    elimination.prepare(chain(j), d.kin[j], x.segment<3>(L.wrench(j)));
    elimination.input_coupling(coupling.leftCols<na>());
    out.segment(L.joint_row(j), L.np).noalias() = -coupling * du_j;
  }
  return out;
}

Eigen::VectorXd ForwardEquilibrium::straight_state(const Pose& pose) const {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(layout_.size());
  x.segment<3>(layout_.pose()) = pose;
  return x;
}

Wrench ForwardEquilibrium::tip_wrench_about_tip(const Eigen::VectorXd& x, int j,
                                                const ForwardData& d) const {
  const Eigen::Vector3d F = x.segment<3>(layout_.wrench(j));
  const se2::Vec2 tip = d.kin[j].tip.t;
  return {F(0), F(1), F(2) - se2::cross(tip, F.head<2>())};
}

}  // namespace ppcm
