#include "limb_elimination.hpp"

namespace ppcm {

void LimbElimination::prepare(const LimbChain& chain, const LimbKinematics& kin, const Eigen::Vector3d& F) {
  chain_ = &chain;
  kin_ = &kin;
  const auto& J = kin.spatial_jacobian;
  a_.resize(J.cols());
  for (int i = 0; i < J.cols(); ++i) a_(i) = F.head<2>().dot(se2::perp(J.col(i).head<2>()));
}

void LimbElimination::solve(Eigen::Ref<Eigen::VectorXd> b) const {
  // k_i y_i - sum_{k<i} (omega_k a_i - omega_i a_k) y_k = b_i, passive k, i only
  const auto& J = kin_->spatial_jacobian;
  const Eigen::VectorXd& K = chain_->passive_stiffness;
  const int off = LimbChain::kNumActuated;
  double sum_omega_y = 0.0, sum_a_y = 0.0;
  for (int i = 0; i < b.size(); ++i) {
    const double omega = J(2, off + i), a = a_(off + i);
    const double y = (b(i) + a * sum_omega_y - omega * sum_a_y) / K(i);
    b(i) = y;
    sum_omega_y += omega * y;
    sum_a_y += a * y;
  }
}

Eigen::Matrix<double, Eigen::Dynamic, 2> LimbElimination::input_coupling() const {
  const auto& J = kin_->spatial_jacobian;
  const int off = LimbChain::kNumActuated, np = static_cast<int>(J.cols()) - off;
  Eigen::Matrix<double, Eigen::Dynamic, 2> out(np, 2);
  for (int i = 0; i < np; ++i)
    for (int k = 0; k < off; ++k) out(i, k) = J(2, k) * a_(off + i) - J(2, off + i) * a_(k);
  return out;
}

}  // namespace ppcm
