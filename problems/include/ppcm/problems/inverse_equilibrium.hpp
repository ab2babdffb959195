// The redundant inverse problem (docs/model.md §9): the platform pose and load are
// given; the unknowns are, in this order, the named blocks
//   u                           the six inputs (q1, psi1, q2, psi2, q3, psi3)
//   theta_1, theta_2, theta_3   passive joints (np each)
//   F_1, F_2, F_3               spatial tip wrenches (as in ForwardEquilibrium)
// and the equality constraints are the forward residual at the given pose
// (3 np + 12 rows): three more unknowns than equations, the redundancy that
// an InverseObjective resolves. Bounds: the actuator limits on u.
#pragma once

#include <Eigen/Core>

#include "ppcm/problems/forward_equilibrium.hpp"

namespace ppcm {

struct InverseLayout {
  int np = 0;
  static constexpr int inputs() { return 0; }
  int theta(int j) const { return 6 + j * np; }
  int wrench(int j) const { return 6 + 3 * np + 3 * j; }
  int size() const { return 6 + 3 * np + 9; }
  int num_constraints() const { return 3 * np + 12; }
};

class InverseEquilibrium {
 public:
  InverseEquilibrium(std::shared_ptr<const Manipulator> manipulator, const Pose& pose, const Wrench& load);
  // Builds a Manipulator of its own (use the one above to share it).
  InverseEquilibrium(const Model& model, const Pose& pose, const Wrench& load);

  const InverseLayout& layout() const { return layout_; }
  const Model& model() const { return forward_.model(); }
  const std::shared_ptr<const Manipulator>& manipulator() const { return forward_.manipulator(); }
  const Pose& pose() const { return pose_; }
  const Wrench& load() const { return forward_.load(); }
  // The forward problem at the given pose (its inputs are those of the
  // last call to forward_at).
  const ForwardEquilibrium& forward() const { return forward_; }
  ForwardEquilibrium forward_at(const Inputs& u) const;
  ForwardData make_data() const;

  // Constraints (the forward residual) and their Jacobian (num_constraints x size).
  bool evaluate(const Eigen::VectorXd& y, Eigen::VectorXd* constraints, Eigen::MatrixXd* jacobian,
                ForwardData& data) const;

  Inputs inputs_of(const Eigen::VectorXd& y) const { return y.head<6>(); }
  Eigen::VectorXd forward_state_of(const Eigen::VectorXd& y) const;  // (theta, F, pose)
  Eigen::VectorXd pack(const Inputs& u, const Eigen::VectorXd& forward_state) const;

  // Lower and upper bounds of every unknown (+-inf where there is none).
  void bounds(Eigen::VectorXd* lower, Eigen::VectorXd* upper) const;

 private:
  ForwardEquilibrium forward_;
  InverseLayout layout_;
  Pose pose_;
};

}  // namespace ppcm
