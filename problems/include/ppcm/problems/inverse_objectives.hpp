// Objectives that resolve the redundancy of the inverse problem, each with
// its exact gradient with respect to all inverse unknowns (InverseLayout).
//
// Scaling. Translations and rotations are made commensurable with the strip
// length l (mean over the limbs): q is measured in units of l, and for the
// stiffness along a direction the rotation is measured as the arc l*phi.
#pragma once

#include <memory>
#include <string>

#include <Eigen/Core>

#include "ppcm/problems/inverse_equilibrium.hpp"

namespace ppcm {

class InverseObjective {
 public:
  virtual ~InverseObjective() = default;
  virtual std::string name() const = 0;
  // f(y) and, if gradient is not null, df/dy. False where f cannot be
  // evaluated: a stiffness objective where the compliance is singular or not
  // positive definite (straight strips, an unstable equilibrium).
  virtual bool evaluate(const InverseEquilibrium& problem, const Eigen::VectorXd& y, double* value,
                        Eigen::VectorXd* gradient) const = 0;
  // Whether f involves the Cartesian stiffness (needs a regular equilibrium).
  virtual bool uses_stiffness() const { return false; }
};

double characteristic_length(const Model& model);

// `nearest`: 1/2 (u - u_ref)^T W (u - u_ref), W = diag(1/l^2, 1, ...):
// 1/2 sum ((q_j - q_ref,j)/l)^2 + (psi_j - psi_ref,j)^2. Public, because the
// Gauss-Newton backend solves exactly this objective and needs u_ref and W.
class NearestObjective final : public InverseObjective {
 public:
  NearestObjective(const Inputs& reference, double length);
  std::string name() const override { return "nearest"; }
  bool evaluate(const InverseEquilibrium& problem, const Eigen::VectorXd& y, double* value,
                Eigen::VectorXd* gradient) const override;
  const Inputs& reference() const { return reference_; }
  const Inputs& weights() const { return weights_; }

 private:
  Inputs reference_, weights_;
};
std::unique_ptr<InverseObjective> make_nearest_objective(const Inputs& reference, double length);
// `min-energy`: the elastic energy 1/2 sum theta^T K_p theta [J].
std::unique_ptr<InverseObjective> make_min_energy_objective();
// `target-stiffness`: |K_t^-1/2 (K - K_t) K_t^-1/2|_F^2 for a symmetric
// positive definite target K_t: dimensionless, the same for every unit and
// scaling, and every direction counts relative to the target's own stiffness
// there (0 when met; <= 1e-4 means every relative error is within 1 %).
std::unique_ptr<InverseObjective> make_target_stiffness_objective(const Eigen::Matrix3d& target);
// `max-stiffness`: the compliance d~^T C~ d~ along the unit scaled direction
// d~ = (dx, dy, l dphi)/|.| [m/N], minimised; its inverse is the stiffness
// along d [N/m].
std::unique_ptr<InverseObjective> make_max_stiffness_objective(const Eigen::Vector3d& direction, double length);

}  // namespace ppcm
