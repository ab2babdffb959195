// The forward kinetostatic equilibrium of docs/model.md §5, posed once for every
// backend. Inputs and load are given; the unknowns are, in this order, the
// named variable blocks
//   theta_1, theta_2, theta_3   passive joints of each limb (np each)
//   F_1, F_2, F_3               spatial tip wrench of each limb (f, m_O): the
//                               platform's wrench on the strip tip, moment
//                               about the world origin
//   pose                        platform (x, y, phi)
// and the residual rows are
//   closure_j   log(g_tip,j * g_clamp,j^-1)^vee            (3 per limb)
//   platform    F_e(pose) - F_1 - F_2 - F_3 (spatial)      (3)
//   joints_j    K_p theta_j - J_p,j^T F_j                   (np per limb)
// The closed-form Jacobian is the paper's eq. 8; its joint block K_p - K_J
// is lower triangular (K_J strictly so), which the structured Newton uses.
#pragma once

#include <array>
#include <optional>

#include <Eigen/Core>

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/limb_kinematics.hpp"
#include "ppcm/core/manipulator.hpp"
#include "ppcm/core/model.hpp"

namespace ppcm {

struct ForwardLayout {
  int np = 0;  // passive joints per limb
  int theta(int j) const { return j * np; }
  int wrench(int j) const { return 3 * np + 3 * j; }
  int pose() const { return 3 * np + 9; }
  int size() const { return 3 * np + 12; }
  // residual rows
  int closure_row(int j) const { return 3 * j; }
  int platform_row() const { return 9; }
  int joint_row(int j) const { return 12 + j * np; }
};

// Workspace of one ForwardEquilibrium (Pinocchio's Model/Data split): sized
// once, reused by every evaluation.
struct ForwardData {
  std::array<Eigen::VectorXd, kNumLimbs> joints;  // q, psi, theta_j
  std::array<LimbKinematics, kNumLimbs> kin;
  std::array<se2::Tangent, kNumLimbs> closure;             // c_j
  std::array<Eigen::Matrix3d, kNumLimbs> J_closure_tip;    // dc_j / d(spatial tip twist)
  std::array<Eigen::Matrix3d, kNumLimbs> J_closure_pose;   // dc_j / d pose
  Eigen::Matrix3d J_load_pose;                             // d F_e(pose) / d pose
  Eigen::MatrixXd K_J;                                     // m x m scratch
  // InverseEquilibrium's: its unknowns in the forward layout, and the
  // residual's Jacobians in the state and in the inputs.
  Eigen::VectorXd inverse_x;
  Eigen::MatrixXd inverse_J_x, inverse_J_u;
};

class ForwardEquilibrium {
 public:
  ForwardEquilibrium(std::shared_ptr<const Manipulator> manipulator, const Inputs& inputs, const Wrench& load);
  // Builds a Manipulator of its own (use the one above to share it).
  ForwardEquilibrium(const Model& model, const Inputs& inputs, const Wrench& load);

  const ForwardLayout& layout() const { return layout_; }
  const std::shared_ptr<const Manipulator>& manipulator() const { return manipulator_; }
  const Model& model() const { return manipulator_->model; }
  const LimbChain& chain(int j) const { return manipulator_->chains[j]; }
  const Inputs& inputs() const { return inputs_; }
  const Wrench& load() const { return load_; }
  void set_inputs(const Inputs& u) { inputs_ = u; }
  void set_load(const Wrench& w) { load_ = w; }
  // With a held pose the platform rows become pose - held (Jacobian: I on
  // the pose, nothing on the wrenches): each strip is then solved with its
  // tip clamped at the held platform, the limbs apart. How a guessed pose
  // fixes the strips' shapes before the platform is released.
  void set_held_pose(const std::optional<Pose>& pose) { held_pose_ = pose; }
  const std::optional<Pose>& held_pose() const { return held_pose_; }

  ForwardData make_data() const;

  // Residual and (if jacobian is not null) the dense closed-form Jacobian.
  // Returns false where the equations cannot be evaluated (non-finite x).
  // Always leaves data holding the kinematics and closure blocks at x.
  bool evaluate(const Eigen::VectorXd& x, Eigen::VectorXd* residual, Eigen::MatrixXd* jacobian,
                ForwardData& data) const {
    return evaluate_at(inputs_, x, residual, jacobian, nullptr, data);
  }
  // The same at other inputs u, and (if input_jacobian is not null) the
  // derivative of the residual with respect to u (size() x 6): what the
  // inverse problem adds to the unknowns.
  bool evaluate_at(const Inputs& u, const Eigen::VectorXd& x, Eigen::VectorXd* residual, Eigen::MatrixXd* jacobian,
                   Eigen::MatrixXd* input_jacobian, ForwardData& data) const;

  // The straight, unloaded state at the inputs of a straight configuration.
  Eigen::VectorXd straight_state(const Pose& pose) const;

  // The derivative of the residual at x along the input direction du
  // (size()): input_jacobian * du without input_jacobian's m x m K_J, in
  // O(n). Needs data evaluated at x and the inputs of that evaluation.
  Eigen::VectorXd input_derivative(const Eigen::VectorXd& x, const Inputs& du, const ForwardData& data) const;

  // Tip wrench of limb j as the interface reports it: world components,
  // moment about the tip point (needs data evaluated at x).
  Wrench tip_wrench_about_tip(const Eigen::VectorXd& x, int j, const ForwardData& data) const;

  // Load as a spatial wrench at the given pose (moment about the world origin).
  Eigen::Vector3d spatial_load(const Pose& pose) const;
  // The derivative of the residual at x with respect to the load (fx, fy, mz)
  // (size() x 3): the load enters only the platform rows, through
  // spatial_load(pose), so every other row is zero (all rows with a held
  // pose). Continuation along a load path uses it (solvers/drive/path).
  Eigen::MatrixXd load_jacobian(const Eigen::VectorXd& x) const;

 private:
  std::shared_ptr<const Manipulator> manipulator_;
  ForwardLayout layout_;
  Inputs inputs_;
  Wrench load_;
  std::optional<Pose> held_pose_;
};

// The clamp frame of limb j on the platform at `pose` (tangent angle).
se2::SE2 clamp_frame(const Model& model, int j, const Pose& pose);
// d(left perturbation of the platform frame) / d(x, y, phi).
Eigen::Matrix3d platform_twist_jacobian(const Pose& pose);

}  // namespace ppcm
