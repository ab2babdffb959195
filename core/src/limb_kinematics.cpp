#include "ppcm/core/limb_kinematics.hpp"

#include <cmath>

namespace ppcm {

using se2::perp;
using se2::SE2;
using se2::Vec2;

void limb_forward_kinematics(const LimbChain& chain, const Eigen::Ref<const Eigen::VectorXd>& joints,
                             LimbKinematics* out) {
  const int m = chain.num_joints();
  SE2 G;  // product of the exponentials of the joints before i
  double c = 1.0, s = 0.0;
  for (int i = 0; i < m; ++i) {
    const se2::Tangent& z = chain.twists[i];
    // Ad(G) zeta = (R v + omega (t_y, -t_x), omega)
    out->spatial_jacobian(0, i) = c * z(0) - s * z(1) + z(2) * G.t.y();
    out->spatial_jacobian(1, i) = s * z(0) + c * z(1) - z(2) * G.t.x();
    out->spatial_jacobian(2, i) = z(2);
    G = se2::compose(G, se2::exp(z * joints(i)));
    c = std::cos(G.angle);
    s = std::sin(G.angle);
  }
  out->tip = se2::compose(G, chain.tip_reference);
}

void limb_wrench_jacobian(const LimbKinematics& kin, const Eigen::Vector3d& F,
                          Eigen::Ref<Eigen::MatrixXd> K_J) {
  // F^T ad(J_k) J_i = omega_k a_i - omega_i a_k with a = f . perp(v).
  const auto& J = kin.spatial_jacobian;
  const int m = static_cast<int>(J.cols());
  const Vec2 f = F.head<2>();
  K_J.setZero();
  for (int i = 0; i < m; ++i) {
    const double a_i = f.dot(perp(J.col(i).head<2>()));
    for (int k = 0; k < i; ++k) {
      const double a_k = f.dot(perp(J.col(k).head<2>()));
      K_J(i, k) = J(2, k) * a_i - J(2, i) * a_k;
    }
  }
}

void limb_tip_force_hessian(const LimbKinematics& kin, const Vec2& f,
                            Eigen::Ref<Eigen::MatrixXd> H) {
  // d^2 p_tip/(d theta_i d theta_k) = omega_e perp(v_l) - omega_i omega_k p_tip,
  // e the earlier and l the later of (i, k).
  const auto& J = kin.spatial_jacobian;
  const int m = static_cast<int>(J.cols());
  const double b = f.dot(kin.tip.t);
  for (int l = 0; l < m; ++l) {
    const double a_l = f.dot(perp(J.col(l).head<2>()));
    for (int e = 0; e <= l; ++e) {
      const double h = J(2, e) * a_l - J(2, e) * J(2, l) * b;
      H(e, l) = h;
      H(l, e) = h;
    }
  }
}

void limb_tip_point_jacobian(const LimbKinematics& kin,
                             Eigen::Ref<Eigen::Matrix<double, 2, Eigen::Dynamic>> Jp) {
  const auto& J = kin.spatial_jacobian;
  const Vec2 pt = perp(kin.tip.t);
  for (int i = 0; i < J.cols(); ++i) Jp.col(i) = J.col(i).head<2>() + J(2, i) * pt;
}

std::vector<Vec2> strip_points(const LimbChain& chain, const LimbKinematics& kin) {
  std::vector<Vec2> pts;
  pts.reserve(chain.num_joints());
  for (int i = 1; i < chain.num_joints(); ++i)  // joint 1 is psi, at the base
    if (chain.types[i] == JointType::kRevolute) pts.push_back(kin.revolute_point(i));
  pts.push_back(kin.tip.t);
  return pts;
}

}  // namespace ppcm
