// The forward equilibrium in its energy form (docs/model.md §6): a stationary
// point of the total potential
//   V(theta, pose) = sum_j 1/2 theta_j^T K_p theta_j - (fx x + fy y + mz phi)
// subject to the closure of each limb,
//   c_j = (p_tip,j - o - R(phi) a_j,  alpha_tip,j - phi - pi/2 - beta_j) = 0.
// With the Lagrangian V - sum_j lambda_j . c_j, the multiplier lambda_j is the
// platform's wrench on tip j (world components, moment about the tip point).
// The variables, in order: theta_1, theta_2, theta_3 (np each), pose (3).
// This is the form of the constrained backends (Ipopt, NLopt) and of the
// stiffness and stability analysis, which needs its Lagrangian Hessian.
#pragma once

#include <array>

#include <Eigen/Core>

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/limb_kinematics.hpp"
#include "ppcm/core/manipulator.hpp"
#include "ppcm/core/model.hpp"

namespace ppcm {

struct EnergyLayout {
  int np = 0;
  int theta(int j) const { return j * np; }
  int pose() const { return 3 * np; }
  int size() const { return 3 * np + 3; }
  static constexpr int kNumConstraints = 9;
  int constraint_row(int j) const { return 3 * j; }
};

struct EnergyData {
  std::array<Eigen::VectorXd, kNumLimbs> joints;
  std::array<LimbKinematics, kNumLimbs> kin;
  std::array<Eigen::Matrix<double, 3, Eigen::Dynamic>, kNumLimbs> A_theta;  // dc_j/dtheta_j
  std::array<Eigen::Matrix3d, kNumLimbs> A_pose;                          // dc_j/dpose
  Eigen::Matrix<double, 2, Eigen::Dynamic> tip_jacobian;                  // 2 x m
  Eigen::MatrixXd scratch;                                                 // m x m
};

class EnergyEquilibrium {
 public:
  EnergyEquilibrium(std::shared_ptr<const Manipulator> manipulator, const Inputs& inputs, const Wrench& load);
  // Builds a Manipulator of its own (use the one above to share it).
  EnergyEquilibrium(const Model& model, const Inputs& inputs, const Wrench& load);

  const EnergyLayout& layout() const { return layout_; }
  const Model& model() const { return manipulator_->model; }
  const LimbChain& chain(int j) const { return manipulator_->chains[j]; }
  const Inputs& inputs() const { return inputs_; }
  const Wrench& load() const { return load_; }
  EnergyData make_data() const;
  // Sizes d for this problem in place (no allocation when it already is);
  // without the m x m scratch, for the O(n) paths that never touch it.
  void size_data(EnergyData* d, bool with_scratch = true) const;

  double energy(const Eigen::VectorXd& x) const;
  void energy_gradient(const Eigen::VectorXd& x, Eigen::VectorXd* g) const;

  // Kinematics, constraints c (9) and their Jacobian blocks into data.
  // Returns false where x is not finite.
  bool evaluate_constraints(const Eigen::VectorXd& x, Eigen::VectorXd* c, EnergyData& data) const;
  // The dense 9 x size() constraint Jacobian from the blocks in data.
  void constraint_jacobian(const EnergyData& data, Eigen::MatrixXd* A) const;

  // Hessian blocks of the Lagrangian sigma V - lambda . c at the point of the
  // last evaluate_constraints: limb j's joint block (np x np) and the pose
  // block (3 x 3). The blocks between limbs and between joints and pose are
  // zero (the closure separates them).
  void hessian_limb_block(int j, const Eigen::Vector3d& lambda_j, double sigma, EnergyData& data,
                          Eigen::Ref<Eigen::MatrixXd> H) const;
  Eigen::Matrix3d hessian_pose_block(const Eigen::VectorXd& x, const Eigen::Matrix<double, 9, 1>& lambda) const;
  // The full dense Hessian (size() x size()), from the blocks.
  void lagrangian_hessian(const Eigen::VectorXd& x, const Eigen::Matrix<double, 9, 1>& lambda,
                          double sigma, EnergyData& data, Eigen::MatrixXd* H) const;

 private:
  std::shared_ptr<const Manipulator> manipulator_;
  EnergyLayout layout_;
  Inputs inputs_;
  Wrench load_;
};

}  // namespace ppcm
