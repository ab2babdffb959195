#include "ppcm/core/limb_kinematics.hpp"

#include <cmath>
#include <utility>

#include "ppcm/core/small_angle.hpp"

namespace ppcm {

using se2::perp;
using se2::SE2;
using se2::Vec2;

void limb_forward_kinematics(const LimbChain& chain, const Eigen::Ref<const Eigen::VectorXd>& joints,
                             LimbKinematics* out) {
  // The product G = exp(zeta_1 theta_1) ... exp(zeta_i theta_i) is kept as
  // (t, angle) and the cosine and sine of its angle, updated by one rotation
  // product per joint: one sincos per joint (the joint's own), where the
  // generic se2::compose(G, se2::exp(.)) took four, and none for the small
  // angles of the strip's joints (small_angle_sin_omc). The rotation product
  // drifts from (cos, sin) of the summed angle by about sqrt(i) round-offs,
  // 1e-15 at thousands of joints.
  const int m = chain.num_joints();
  // Plain doubles, not Vec2: as an Eigen 2-vector the loop-carried t was
  // kept on the stack and its halves reloaded each joint (perf: a third of
  // this function's time on that reload).
  double tx = 0.0, ty = 0.0, angle = 0.0, c = 1.0, s = 0.0;
  eigen_assert(out->spatial_jacobian.cols() == m);
  double* J = out->spatial_jacobian.data();  // column-major 3 x m: column i at J + 3 i
  for (int i = 0; i < m; ++i, J += 3) {
    const se2::Tangent& z = chain.twists[i];
    const double vx = z(0), vy = z(1), w = z(2);
    // Ad(G) zeta = (R v + omega (t_y, -t_x), omega)
    J[0] = c * vx - s * vy + w * ty;
    J[1] = s * vx + c * vy - w * tx;
    J[2] = w;
    const double th = joints(i);
    double dx, dy;  // translation of exp(zeta theta) = V(omega theta) v theta
    if (w == 0.0) {
      dx = vx * th;
      dy = vy * th;
    } else {
      const double a = w * th;
      double sa, omc;  // sin a and 1 - cos a, the latter without cancellation
      small_angle_sin_omc(a, &sa, &omc);
      const double ca = 1.0 - omc;
      dx = sa * vx - omc * vy;
      dy = omc * vx + sa * vy;
      if (w != 1.0) {  // a revolute twist of the plane mostly has a unit axis: no division then
        dx /= w;
        dy /= w;
      }
      const double cn = c * ca - s * sa, sn = s * ca + c * sa;
      tx += c * dx - s * dy;
      ty += s * dx + c * dy;
      angle += a;
      c = cn;
      s = sn;
      continue;
    }
    tx += c * dx - s * dy;
    ty += s * dx + c * dy;
  }
  const SE2& tr = chain.tip_reference;
  out->tip = {Vec2(tx + (c * tr.t.x() - s * tr.t.y()), ty + (s * tr.t.x() + c * tr.t.y())), angle + tr.angle};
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

namespace {
Vec2 tip_point_derivative(const Eigen::Matrix<double, 3, Eigen::Dynamic>& J, const Vec2& tip_perp, int c) {
  return J.col(c).head<2>() + J(2, c) * tip_perp;
}
}  // namespace

Vec2 limb_tip_point_third_derivative(const LimbKinematics& kin, int i, int k, int l) {
  const auto& J = kin.spatial_jacobian;
  // Sort so that c = l is the largest; i, k are the other two.
  if (i > k) std::swap(i, k);
  if (k > l) std::swap(k, l);
  if (i > k) std::swap(i, k);
  return -J(2, i) * J(2, k) * tip_point_derivative(J, perp(kin.tip.t), l);
}

void limb_tip_force_hessian_gradient(const LimbKinematics& kin, const Vec2& f,
                                     const Eigen::Ref<const Eigen::MatrixXd>& P, Eigen::Ref<Eigen::VectorXd> g) {
  const auto& J = kin.spatial_jacobian;
  const int m = static_cast<int>(J.cols());
  for (int c = 0; c < m; ++c) {  // the shells, held in g
    double one = J(2, c) * P(c, c);
    for (int i = 0; i < c; ++i) one += J(2, i) * (P(i, c) + P(c, i));
    g(c) = one;
  }
  limb_tip_force_hessian_gradient_from_shells(kin, f, g, g);
}

void limb_tip_force_hessian_gradient_from_shells(const LimbKinematics& kin, const Vec2& f,
                                                 const Eigen::Ref<const Eigen::VectorXd>& shells,
                                                 Eigen::Ref<Eigen::VectorXd> g) {
  // f . d^3 p_tip/(i, k, a) = omega_r omega_s h_c with h_c = -f . d_c, c the
  // largest index and {r, s} the rest. With the pairs (i, k) grouped by
  // their largest index c (the shells of P), a pair before a contributes
  // h_a omega_c one_c, a pair not before it omega_a h_c one_c:
  //   g(a) = h_a sum_{c<a} omega_c one_c + omega_a (h_a one_a + sum_{c>a} h_c one_c).
  // shells(a) is read before g(a) is written, so the two may alias.
  const auto& J = kin.spatial_jacobian;
  const int m = static_cast<int>(J.cols());
  const Vec2 tp = perp(kin.tip.t);
  auto h = [&](int c) { return -f.dot(tip_point_derivative(J, tp, c)); };
  double after = 0.0;  // sum_{c>a} h_c one_c, all c first
  for (int c = 0; c < m; ++c) after += h(c) * shells(c);
  double before = 0.0;  // sum_{c<a} omega_c one_c
  for (int a = 0; a < m; ++a) {
    const double one = shells(a), ha = h(a);
    after -= ha * one;
    g(a) = ha * before + J(2, a) * (ha * one + after);
    before += J(2, a) * one;
  }
}

Vec2 limb_tip_force_hessian_contraction(const LimbKinematics& kin, const Eigen::Ref<const Eigen::VectorXd>& shells) {
  // limb_tip_force_hessian: H(e, l) = omega_e (f . perp(v_l) - omega_l f . p_tip), e <= l;
  // summed against P, the pairs with larger index l give shells(l) times that bracket.
  const auto& J = kin.spatial_jacobian;
  Vec2 s = Vec2::Zero();
  for (int l = 0; l < J.cols(); ++l) s += shells(l) * (perp(J.col(l).head<2>()) - J(2, l) * kin.tip.t);
  return s;
}

void limb_tip_point_jacobian_gradient(const LimbKinematics& kin,
                                      const Eigen::Ref<const Eigen::Matrix<double, 2, Eigen::Dynamic>>& Q,
                                      Eigen::Ref<Eigen::VectorXd> g) {
  // sum_i Q_i . omega_min(i,a) perp(d_max(i,a))
  //   = perp(d_a) . sum_{i<a} omega_i Q_i + omega_a sum_{i>=a} Q_i . perp(d_i).
  const auto& J = kin.spatial_jacobian;
  const int m = static_cast<int>(J.cols());
  const Vec2 tp = perp(kin.tip.t);
  double tail = 0.0;  // sum_{i>=a} Q_i . perp(d_i)
  for (int i = 0; i < m; ++i) tail += Q.col(i).dot(perp(tip_point_derivative(J, tp, i)));
  Vec2 head = Vec2::Zero();  // sum_{i<a} omega_i Q_i
  for (int a = 0; a < m; ++a) {
    const Vec2 pd = perp(tip_point_derivative(J, tp, a));
    g(a) = pd.dot(head) + J(2, a) * tail;
    tail -= Q.col(a).dot(pd);
    head += J(2, a) * Q.col(a);
  }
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
