#include "ppcm/problems/cantilever.hpp"

#include <cmath>

namespace ppcm {

const std::array<CantileverReference, 4>& cantilever_table() {
  static const std::array<CantileverReference, 4> table{{
      {1.0, 0.30172, 0.05643, 0.46135},
      {2.0, 0.49346, 0.16064, std::nullopt},
      {5.0, 0.71379, 0.38763, std::nullopt},
      {10.0, 0.81061, 0.55500, 1.43029},
  }};
  return table;
}

CantileverProblem::CantileverProblem(const StripProperties& strip, int segments, double alpha) {
  Model m = default_model();
  m.strips[0] = strip;
  m.discretization = {segments, false};
  chain_ = make_limb_chain(m, 0);  // default rail 0: base at the origin, along +y
  kin_.resize(chain_.num_joints());
  joints_ = Eigen::VectorXd::Zero(chain_.num_joints());
  tip_jacobian_.resize(2, chain_.num_joints());
  hessian_.resize(chain_.num_joints(), chain_.num_joints());
  force_ = {alpha * strip.bending_stiffness() / (strip.length * strip.length), 0.0};
}

bool CantileverProblem::evaluate(const Eigen::VectorXd& x, Eigen::VectorXd* r, Eigen::MatrixXd* J) {
  if (!x.allFinite()) return false;
  const int np = chain_.num_passive();
  joints_.tail(np) = x;
  limb_forward_kinematics(chain_, joints_, &kin_);
  if (r) {
    limb_tip_point_jacobian(kin_, tip_jacobian_);
    *r = chain_.passive_stiffness.cwiseProduct(x) - tip_jacobian_.rightCols(np).transpose() * force_;
  }
  if (J) {
    limb_tip_force_hessian(kin_, force_, hessian_);
    *J = -hessian_.bottomRightCorner(np, np);
    J->diagonal() += chain_.passive_stiffness;
  }
  return true;
}

Eigen::Vector3d CantileverProblem::tip_response(const Eigen::VectorXd& x) {
  joints_.tail(chain_.num_passive()) = x;
  limb_forward_kinematics(chain_, joints_, &kin_);
  const double L = chain_.strip_length;
  // Base at the origin along +y; the load along +x.
  return {kin_.tip.t.x() / L, 1.0 - kin_.tip.t.y() / L, std::abs(kin_.tip.angle - M_PI / 2)};
}

}  // namespace ppcm
