// A test problem with its own reference solution: one default strip clamped
// at the origin along +y, under a dead transverse tip load P (along +x), with
// alpha = P L^2 / EI. Unknowns: the strip's passive joints. The residual is
// the gradient of 1/2 theta^T K theta - P . p_tip (the same limb kinematics as
// the manipulator), its Jacobian the Hessian K - P . d^2 p_tip/dtheta^2.
// Reference: Bisshopp & Drucker (1945), Mattiasson (1981), via docs/model.md §15.
#pragma once

#include <optional>

#include "ppcm/core/limb_chain.hpp"
#include "ppcm/core/limb_kinematics.hpp"
#include "ppcm/problems/residual.hpp"

namespace ppcm {

struct CantileverReference {
  double alpha, deflection, shortening;  // v/L, u/L
  std::optional<double> tip_angle;       // rad, where tabulated
};
// The published values for alpha = 1, 2, 5, 10.
const std::array<CantileverReference, 4>& cantilever_table();

class CantileverProblem final : public Residual {
 public:
  CantileverProblem(const StripProperties& strip, int segments, double alpha);
  int num_unknowns() const override { return chain_.num_passive(); }
  int num_residuals() const override { return chain_.num_passive(); }
  bool evaluate(const Eigen::VectorXd& x, Eigen::VectorXd* r, Eigen::MatrixXd* J) override;

  Eigen::VectorXd start() const { return Eigen::VectorXd::Zero(num_unknowns()); }
  // Tip deflection v/L, shortening u/L and tip rotation at a solution.
  Eigen::Vector3d tip_response(const Eigen::VectorXd& x);

 private:
  LimbChain chain_;
  LimbKinematics kin_;
  Eigen::VectorXd joints_;
  Eigen::Matrix<double, 2, Eigen::Dynamic> tip_jacobian_;
  Eigen::MatrixXd hessian_;
  se2::Vec2 force_;
};

}  // namespace ppcm
