// Cartesian stiffness, compliance and stability of an equilibrium, derived
// analytically from the energy form (docs/model.md §6-§8): no finite differences.
//
// Method. The admissible variations (dtheta, dpose) satisfy A dx = 0 (the
// linearised closure). Per limb, split dtheta_j into the part that moves the
// tip (range of A_j^T) and the part that does not (null space Z_j). The
// reduced Hessian of the Lagrangian is then block-arrowhead: one block per
// limb with its tip held (Z_j^T H_j Z_j) and a border on the admissible
// platform directions W. By Haynsworth's inertia additivity it is positive
// definite iff every limb block and the Schur complement S on W are. The
// compliance is C = W S^-1 W^T; directions that no admissible variation can
// move (straight inextensible strips) are missing from W, so C is singular
// there and K = C^-1 is undefined.
#pragma once

#include <optional>

#include <Eigen/Core>

#include "ppcm/problems/energy_equilibrium.hpp"
#include "ppcm/problems/forward_equilibrium.hpp"
#include "ppcm/problems/inverse_equilibrium.hpp"

namespace ppcm {

struct EquilibriumAnalysis {
  Eigen::Matrix3d compliance = Eigen::Matrix3d::Zero();  // d(x, y, phi) / d(fx, fy, mz)
  std::optional<Eigen::Matrix3d> stiffness;               // when C is regular
  bool stable = false;
  // Smallest eigenvalue among the limbs' tip-held reduced Hessians and the
  // platform Schur complement (orthonormal bases; N m/rad for joint
  // directions): positive iff stable.
  double stability_margin = 0.0;
  // False where the tip wrenches are not determined by the equilibrium
  // (a self-stress is possible, e.g. parallel straight strips).
  bool wrenches_unique = true;
  int platform_freedom = 3;  // dimension of the admissible platform motions
};

// x: energy-form variables at an equilibrium; lambda: the tip wrenches
// (moment about the tip), 3 per limb.
EquilibriumAnalysis analyze_equilibrium(const EnergyEquilibrium& problem, const Eigen::VectorXd& x,
                                        const Eigen::Matrix<double, 9, 1>& lambda);

// The analysis of a forward state (forward layout), through the energy form.
EquilibriumAnalysis analyze_forward_state(const ForwardEquilibrium& problem, const Eigen::VectorXd& x);
// The analysis of the equilibrium held by the inverse unknowns y.
EquilibriumAnalysis analyze_inverse_point(const InverseEquilibrium& problem, const Eigen::VectorXd& y);

}  // namespace ppcm
