#include "ppcm/problems/energy_equilibrium.hpp"

#include <cmath>

#include <Eigen/Geometry>

namespace ppcm {

EnergyEquilibrium::EnergyEquilibrium(std::shared_ptr<const Manipulator> manipulator, const Inputs& inputs,
                                     const Wrench& load)
    : manipulator_(std::move(manipulator)), inputs_(inputs), load_(load) {
  layout_.np = manipulator_->passive_joints_per_limb;
}

EnergyEquilibrium::EnergyEquilibrium(const Model& model, const Inputs& inputs, const Wrench& load)
    : EnergyEquilibrium(make_manipulator(model), inputs, load) {}

EnergyData EnergyEquilibrium::make_data() const {
  EnergyData d;
  size_data(&d);
  return d;
}

void EnergyEquilibrium::size_data(EnergyData* d, bool with_scratch) const {
  const int m = chain(0).num_joints();
  for (int j = 0; j < kNumLimbs; ++j) {
    d->joints[j].resize(m);
    d->kin[j].resize(m);
    d->A_theta[j].resize(3, layout_.np);
  }
  if (with_scratch) d->scratch.resize(m, m);
  d->tip_jacobian.resize(2, m);
}

double EnergyEquilibrium::energy(const Eigen::VectorXd& x) const {
  double e = -load_.dot(x.segment<3>(layout_.pose()));
  for (int j = 0; j < kNumLimbs; ++j) {
    const auto th = x.segment(layout_.theta(j), layout_.np);
    e += 0.5 * th.dot(chain(j).passive_stiffness.cwiseProduct(th));
  }
  return e;
}

void EnergyEquilibrium::energy_gradient(const Eigen::VectorXd& x, Eigen::VectorXd* g) const {
  g->resize(layout_.size());
  for (int j = 0; j < kNumLimbs; ++j)
    g->segment(layout_.theta(j), layout_.np) =
        chain(j).passive_stiffness.cwiseProduct(x.segment(layout_.theta(j), layout_.np));
  g->segment<3>(layout_.pose()) = -load_;
}

bool EnergyEquilibrium::evaluate_constraints(const Eigen::VectorXd& x, Eigen::VectorXd* c,
                                             EnergyData& d) const {
  if (!x.allFinite()) return false;
  const int np = layout_.np;
  const Pose pose = x.segment<3>(layout_.pose());
  const Eigen::Matrix2d R = Eigen::Rotation2Dd(pose(2)).toRotationMatrix();
  if (c) c->resize(EnergyLayout::kNumConstraints);
  for (int j = 0; j < kNumLimbs; ++j) {
    d.joints[j](0) = prismatic_input(inputs_, j);
    d.joints[j](1) = revolute_input(inputs_, j);
    d.joints[j].tail(np) = x.segment(layout_.theta(j), np);
    limb_forward_kinematics(chain(j), d.joints[j], &d.kin[j]);
    const se2::Vec2 Ra = R * model().attachments[j];
    if (c) {
      c->segment<2>(3 * j) = d.kin[j].tip.t - pose.head<2>() - Ra;
      (*c)(3 * j + 2) = d.kin[j].tip.angle - pose(2) - M_PI / 2 - model().clamp_angles[j];
    }
    limb_tip_point_jacobian(d.kin[j], d.tip_jacobian);
    d.A_theta[j].topRows<2>() = d.tip_jacobian.rightCols(np);
    d.A_theta[j].row(2) = d.kin[j].spatial_jacobian.row(2).tail(np);
    d.A_pose[j] = -Eigen::Matrix3d::Identity();
    d.A_pose[j].block<2, 1>(0, 2) = -se2::perp(Ra);
  }
  return c == nullptr || c->allFinite();
}

void EnergyEquilibrium::constraint_jacobian(const EnergyData& d, Eigen::MatrixXd* A) const {
  A->setZero(EnergyLayout::kNumConstraints, layout_.size());
  for (int j = 0; j < kNumLimbs; ++j) {
    A->block(3 * j, layout_.theta(j), 3, layout_.np) = d.A_theta[j];
    A->block<3, 3>(3 * j, layout_.pose()) = d.A_pose[j];
  }
}

void EnergyEquilibrium::hessian_limb_block(int j, const Eigen::Vector3d& lambda_j, double sigma,
                                           EnergyData& d, Eigen::Ref<Eigen::MatrixXd> H) const {
  // sigma K_p - f_j . d^2 p_tip/dtheta^2 (the tip angle is linear in theta).
  const int np = layout_.np;
  limb_tip_force_hessian(d.kin[j], lambda_j.head<2>(), d.scratch);
  H = -d.scratch.bottomRightCorner(np, np);
  H.diagonal() += sigma * chain(j).passive_stiffness;
}

Eigen::Matrix3d EnergyEquilibrium::hessian_pose_block(const Eigen::VectorXd& x,
                                                      const Eigen::Matrix<double, 9, 1>& lambda) const {
  // Only d^2 c/dphi^2 = R(phi) a_j is non-zero; the load potential is linear.
  const double phi = x(layout_.pose() + 2);
  const Eigen::Matrix2d R = Eigen::Rotation2Dd(phi).toRotationMatrix();
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (int j = 0; j < kNumLimbs; ++j) H(2, 2) -= lambda.segment<2>(3 * j).dot(R * model().attachments[j]);
  return H;
}

void EnergyEquilibrium::lagrangian_hessian(const Eigen::VectorXd& x, const Eigen::Matrix<double, 9, 1>& lambda,
                                           double sigma, EnergyData& d, Eigen::MatrixXd* H) const {
  const int np = layout_.np;
  H->setZero(layout_.size(), layout_.size());
  for (int j = 0; j < kNumLimbs; ++j)
    hessian_limb_block(j, lambda.segment<3>(3 * j), sigma, d, H->block(layout_.theta(j), layout_.theta(j), np, np));
  H->block<3, 3>(layout_.pose(), layout_.pose()) = hessian_pose_block(x, lambda);
}

}  // namespace ppcm
