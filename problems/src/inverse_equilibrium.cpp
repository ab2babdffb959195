#include "ppcm/problems/inverse_equilibrium.hpp"

#include <limits>

namespace ppcm {

InverseEquilibrium::InverseEquilibrium(std::shared_ptr<const Manipulator> manipulator, const Pose& pose,
                                       const Wrench& load)
    : forward_(std::move(manipulator), Inputs::Zero(), load), pose_(pose) {
  layout_.np = forward_.layout().np;
}

InverseEquilibrium::InverseEquilibrium(const Model& model, const Pose& pose, const Wrench& load)
    : InverseEquilibrium(make_manipulator(model), pose, load) {}

ForwardEquilibrium InverseEquilibrium::forward_at(const Inputs& u) const {
  return ForwardEquilibrium(forward_.manipulator(), u, forward_.load());
}

Eigen::VectorXd InverseEquilibrium::forward_state_of(const Eigen::VectorXd& y) const {
  Eigen::VectorXd x(forward_.layout().size());
  x.head(3 * layout_.np + 9) = y.segment(6, 3 * layout_.np + 9);
  x.tail<3>() = pose_;
  return x;
}

Eigen::VectorXd InverseEquilibrium::pack(const Inputs& u, const Eigen::VectorXd& x) const {
  Eigen::VectorXd y(layout_.size());
  y.head<6>() = u;
  y.tail(3 * layout_.np + 9) = x.head(3 * layout_.np + 9);
  return y;
}

ForwardData InverseEquilibrium::make_data() const {
  ForwardData d = forward_.make_data();
  const int n = forward_.layout().size(), m = forward_.chain(0).num_joints();
  d.K_J.resize(m, m);
  d.inverse_x.resize(n);
  d.inverse_J_x.resize(n, n);
  d.inverse_J_u.resize(n, 6);
  return d;
}

bool InverseEquilibrium::evaluate(const Eigen::VectorXd& y, Eigen::VectorXd* c, Eigen::MatrixXd* J,
                                  ForwardData& data) const {
  // The forward layout is (theta, F, pose) and the inverse one (u, theta, F):
  // the same residual, with the pose columns dropped and the input ones added.
  const int nz = 3 * layout_.np + 9;
  Eigen::VectorXd& x = data.inverse_x;
  x.head(nz) = y.segment(6, nz);
  x.tail<3>() = pose_;
  if (!forward_.evaluate_at(y.head<6>(), x, c, J ? &data.inverse_J_x : nullptr, J ? &data.inverse_J_u : nullptr, data))
    return false;
  if (J) {
    J->resize(layout_.num_constraints(), layout_.size());
    J->leftCols<6>() = data.inverse_J_u;
    J->rightCols(nz) = data.inverse_J_x.leftCols(nz);
  }
  return true;
}

void InverseEquilibrium::bounds(Eigen::VectorXd* lower, Eigen::VectorXd* upper) const {
  const double inf = std::numeric_limits<double>::infinity();
  lower->setConstant(layout_.size(), -inf);
  upper->setConstant(layout_.size(), inf);
  const Model& m = forward_.model();
  for (int j = 0; j < kNumLimbs; ++j) {
    (*lower)(2 * j) = m.prismatic_limits.min;
    (*upper)(2 * j) = m.prismatic_limits.max;
    (*lower)(2 * j + 1) = m.revolute_limits.min;
    (*upper)(2 * j + 1) = m.revolute_limits.max;
  }
}

}  // namespace ppcm
