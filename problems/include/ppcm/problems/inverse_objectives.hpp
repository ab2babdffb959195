// Objectives that resolve the redundancy of the inverse problem, each with
// its exact gradient with respect to all inverse unknowns (InverseLayout).
//
// Scaling. Translations and rotations are made commensurable with the strip
// length l (mean over the limbs): q is measured in units of l, and for the
// stiffness along a direction the rotation is measured as the arc l*phi.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ppcm/problems/inverse_equilibrium.hpp"

namespace ppcm {

// What an objective offers beyond its value and gradient, so that a backend
// can say what it needs (InverseBackend::required_forms) without knowing the
// objective's type.
enum ObjectiveForm : unsigned {
  kValueAndGradient = 1u,  // evaluate(): f and df/dy (every objective)
  kLeastSquares = 2u,      // residuals(): f = 1/2 |r|^2 with dr/dy
  kInputDistance = 4u,     // input_distance(): f = 1/2 (u - u_ref)^T W (u - u_ref)
};
using ObjectiveForms = unsigned;

// f = 1/2 (u - reference)^T diag(weights) (u - reference).
struct InputDistance {
  Inputs reference = Inputs::Zero();
  Inputs weights = Inputs::Ones();
};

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
  virtual ObjectiveForms forms() const { return kValueAndGradient; }

  // Whether the request this objective stands for is met at an optimum of
  // value f (target-stiffness: within its tolerance); if not, *why says by
  // how much. Objectives that only rank points are always met.
  virtual bool met(double value, std::string* why) const {
    (void)value, (void)why;
    return true;
  }
  // Whether met() can fail: the objective states a request (a target to
  // reach) rather than only ranking points. A search stops early once a
  // request is met; an objective that only ranks is searched to the end.
  virtual bool states_request() const { return false; }

  // The least-squares form, where forms() has kLeastSquares: r with
  // 1/2 |r|^2 = f, and (if jacobian is not null) dr/dy, num_residuals x
  // layout.size(). False where it cannot be evaluated (as evaluate()).
  virtual int num_residuals(const InverseLayout& layout) const {
    (void)layout;
    return 0;
  }
  virtual bool residuals(const InverseEquilibrium& problem, const Eigen::VectorXd& y, Eigen::VectorXd* r,
                         Eigen::MatrixXd* jacobian) const {
    (void)problem, (void)y, (void)r, (void)jacobian;
    return false;
  }

  // For objectives that are functions of the compliance alone (the stiffness
  // ones): f from a compliance C, so that a search can rank many equilibria
  // whose C it has from elsewhere. False for the others, and where f is not
  // defined at C (not positive definite).
  virtual bool value_at_compliance(const Eigen::Matrix3d& C, double* value) const {
    (void)C, (void)value;
    return false;
  }
  // How a search that only samples should rank compliances (smaller is
  // better); by default the value. target-stiffness ranks by the squared
  // log-eigenvalues of K_t^-1/2 K K_t^-1/2, which weigh too stiff and too
  // soft alike (its value (lambda - 1)^2 saturates for soft samples, so it
  // would prefer them).
  virtual bool rank_at_compliance(const Eigen::Matrix3d& C, double* rank) const {
    return value_at_compliance(C, rank);
  }

  // The input-distance form, where forms() has kInputDistance; else null.
  virtual const InputDistance* input_distance() const { return nullptr; }
};

double characteristic_length(const Model& model);

// `nearest`: 1/2 (u - u_ref)^T W (u - u_ref), W = diag(1/l^2, 1, ...):
// 1/2 sum ((q_j - q_ref,j)/l)^2 + (psi_j - psi_ref,j)^2. Public, because the
// strategies (pose tracking, multistart walks) build it with a reference of
// their own at every step.
class NearestObjective final : public InverseObjective {
 public:
  NearestObjective(const Inputs& reference, double length);
  std::string name() const override { return "nearest"; }
  bool evaluate(const InverseEquilibrium& problem, const Eigen::VectorXd& y, double* value,
                Eigen::VectorXd* gradient) const override;
  ObjectiveForms forms() const override { return kValueAndGradient | kLeastSquares | kInputDistance; }
  int num_residuals(const InverseLayout&) const override { return 6; }
  bool residuals(const InverseEquilibrium& problem, const Eigen::VectorXd& y, Eigen::VectorXd* r,
                 Eigen::MatrixXd* jacobian) const override;
  const InputDistance* input_distance() const override { return &distance_; }
  const Inputs& reference() const { return distance_.reference; }
  const Inputs& weights() const { return distance_.weights; }

 private:
  InputDistance distance_;
};
std::unique_ptr<InverseObjective> make_nearest_objective(const Inputs& reference, double length);
// `min-energy`: the elastic energy 1/2 sum theta^T K_p theta [J].
std::unique_ptr<InverseObjective> make_min_energy_objective();
// `target-stiffness`: |K_t^-1/2 (K - K_t) K_t^-1/2|_F^2 for a symmetric
// positive definite target K_t: dimensionless, the same for every unit and
// scaling, and every direction counts relative to the target's own stiffness
// there (0 when met). Met when its square root is at most `tolerance`
// (0.01: every relative error within 1 %).
// Least squares: the nine residuals sqrt(2) vec(K_t^-1/2 K K_t^-1/2 - I).
std::unique_ptr<InverseObjective> make_target_stiffness_objective(const Eigen::Matrix3d& target,
                                                                  double tolerance = 0.01);
// How a stiffness K differs from a target K_t, per principal direction of
// the pair: K w = lambda K_t w. relative_errors(i) = lambda_i - 1 (the
// stiffness along w_i relative to the target's there, minus one; ascending);
// directions.col(i) = w_i as (dx, dy, dphi), scaled to unit length.
// target-stiffness's value is the sum of the squared relative errors.
struct StiffnessMismatch {
  Eigen::Vector3d relative_errors = Eigen::Vector3d::Zero();
  Eigen::Matrix3d directions = Eigen::Matrix3d::Identity();
  double largest() const { return relative_errors.cwiseAbs().maxCoeff(); }
};
StiffnessMismatch stiffness_mismatch(const Eigen::Matrix3d& K, const Eigen::Matrix3d& target);
// `max-stiffness`: the compliance d~^T C~ d~ along the unit scaled direction
// d~ = (dx, dy, l dphi)/|.| [m/N], minimised; its inverse is the stiffness
// along d [N/m].
// Least squares: the three residuals sqrt(2) L^T S^-1 d~, C = L L^T (Cholesky).
std::unique_ptr<InverseObjective> make_max_stiffness_objective(const Eigen::Vector3d& direction, double length);

// What make_objective needs besides the name; each objective takes only its
// own (nearest: reference, default the caller's start inputs; target-
// stiffness: target and tolerance; max-stiffness: direction).
struct ObjectiveArguments {
  std::optional<Inputs> reference;
  std::optional<Eigen::Matrix3d> target;
  double stiffness_tolerance = 0.01;
  std::optional<Eigen::Vector3d> direction;
};

// The objectives by the names `ppcm inverse --objective` takes. Throws
// std::invalid_argument naming an unknown objective, a missing argument or
// one that belongs to another objective.
std::unique_ptr<InverseObjective> make_objective(const std::string& name, const Model& model,
                                                 const ObjectiveArguments& arguments);
std::vector<std::string> objective_names();

}  // namespace ppcm
